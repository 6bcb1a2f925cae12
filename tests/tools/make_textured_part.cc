// Writes the textured sample part: a 60 x 40 x 30 mm box with a label-like texture (a checker
// with a red band) as OBJ + MTL + PNG and as a GLB with the texture embedded, and a project
// config that renders both with their own look (docs/cad-import.md):
//   make_textured_part OUT_DIR
//   cad2skill generate --config OUT_DIR/textured.yaml --scenes 2 --out runs/textured
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>

#include "tests/support/textured_part.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  try {
    const std::filesystem::path out = argv[1];
    const cad2skill::Mesh box = cad2skill::testing::TexturedBox({0.06f, 0.04f, 0.03f});
    const cv::Mat label = cad2skill::testing::LabelTexture(256, 8);
    cad2skill::testing::WriteTexturedObj(out, "label_box", box, label);
    cad2skill::testing::GlbMaterial glb;
    glb.base_color_texture = label;
    glb.roughness = 0.4;
    cad2skill::testing::WriteGlb(out / "label_box.glb", box, glb);
    std::ofstream config(out / "textured.yaml");
    config << "# The textured sample part as OBJ + MTL + PNG and as GLB, drawn with the files'\n"
              "# materials (appearance: auto, no colour given).\n"
              "objects:\n"
              "  - {name: label_obj, mesh: label_box.obj, unit: mm, instances: 3}\n"
              "  - {name: label_glb, mesh: label_box.glb, unit: m, instances: 3}\n"
              "render: {renderer: raster}\n"
              "camera: {width: 320, height: 240, fx: 286, fy: 286, cx: 159.5, cy: 119.5,\n"
              "         min_visible_instances: 1}\n";
    std::printf("wrote %s/label_box.{obj,mtl,glb}, label_box_color.png and textured.yaml\n",
                out.string().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_textured_part: %s\n", e.what());
    return 1;
  }
  return 0;
}
