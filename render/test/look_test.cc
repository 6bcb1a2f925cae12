// Objects drawn with their file's materials: texture filtering, the materials read from OBJ + MTL
// and GLB files, and known answers in both renderers (a checker at known UVs, a glTF mirror, a
// normal map of a known tilt).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "assets/mesh_loader.h"
#include "core/error.h"
#include "render/object_look.h"
#include "render/path_tracer.h"
#include "render/randomize.h"
#include "render/rasterizer.h"
#include "tests/support/test_dir.h"
#include "tests/support/textured_part.h"

namespace cad2skill::render {
namespace {

using ::testing::HasSubstr;

TEST(Texture, MipChainAndFilteredLookups) {
  // Values k / 255 are stored exactly in 8 bits.
  Image<float> img(5, 3, 1);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) img.at(x, y) = static_cast<float>(x + 10 * y) / 255.f;
  const Texture t("t", img);
  ASSERT_EQ(t.levels(), 3);  // 5x3, 2x1, 1x1 (OpenGL's sizes)
  EXPECT_EQ(t.level(1).width(), 2);
  EXPECT_EQ(t.level(1).height(), 1);
  // The mean of texels 0, 1, 10, 11 (5.5 / 255), rounded to a byte.
  EXPECT_EQ(t.level(1).at(0, 0), 6);
  // Texel centres give the texel; alpha of a one-channel texture is 1.
  EXPECT_FLOAT_EQ(t.SampleLevel({(3 + 0.5f) / 5, (1 + 0.5f) / 3}, 0).x(), 13 / 255.f);
  EXPECT_FLOAT_EQ(t.SampleLevel({(3 + 0.5f) / 5, (1 + 0.5f) / 3}, 0).w(), 1.f);
  // Repeat: u + 1 is u; halfway between texels 4 and 0 across the seam is their mean.
  EXPECT_FLOAT_EQ(t.SampleLevel({1 + 3.5f / 5, 1.5f / 3}, 0).x(), 13 / 255.f);
  EXPECT_NEAR(t.SampleLevel({0.f, 0.5f / 3}, 0).x(), 2 / 255.f, 1e-7);
  // sRGB: colour channels stored encoded, decoded to the linear value within half a step.
  Image<float> grey(1, 1, 4, 0.2f);
  const Texture s("s", grey, TexelEncoding::kSrgb);
  EXPECT_EQ(s.level(0).at(0, 0, 0), 124);  // 255 * (1.055 * 0.2^(1/2.4) - 0.055) = 124.1
  EXPECT_EQ(s.level(0).at(0, 0, 3), 51);   // alpha stays linear: 0.2 * 255
  EXPECT_NEAR(s.Texel(0, 0, 0, 0), 0.2f, 0.002f);
  // The nearest level, as OpenGL's: a footprint of 1.4 texels (lod 0.49) is level 0, of 1.5
  // (0.58) level 1, of 2 and of 2.8 (lod 1.49) level 1, of 3 (1.58) level 2.
  const Eigen::Vector2f uv(0.3f, 0.4f);
  EXPECT_FLOAT_EQ(t.Sample(uv, 1.f / 5).x(), t.SampleLevel(uv, 0).x());
  EXPECT_FLOAT_EQ(t.Sample(uv, 1.4f / 5).x(), t.SampleLevel(uv, 0).x());
  EXPECT_FLOAT_EQ(t.Sample(uv, 1.5f / 5).x(), t.SampleLevel(uv, 1).x());
  EXPECT_FLOAT_EQ(t.Sample(uv, 2.8f / 5).x(), t.SampleLevel(uv, 1).x());
  EXPECT_FLOAT_EQ(t.Sample(uv, 3.f / 5).x(), t.SampleLevel(uv, 2).x());
  EXPECT_FLOAT_EQ(t.Sample(uv, 100.f).x(), t.Texel(2, 0, 0, 0));
  EXPECT_THROW(Texture("empty", Image<float>()), Error);
}

TEST(LookJitter, HueSaturationValueAsTheColourCode) {
  const Eigen::Vector3f red(0.8f, 0.2f, 0.2f);
  EXPECT_EQ(ApplyJitter({}, red), red);
  LookJitter j;
  j.hue_shift = 2;  // a third of a turn: red to green
  const Eigen::Vector3f g = ApplyJitter(j, red);
  EXPECT_NEAR(g.x(), 0.2f, 1e-6);
  EXPECT_NEAR(g.y(), 0.8f, 1e-6);
  EXPECT_NEAR(g.z(), 0.2f, 1e-6);
  j = {};
  j.saturation_scale = 0;
  j.value_scale = 0.5f;
  const Eigen::Vector3f grey = ApplyJitter(j, red);
  EXPECT_NEAR(grey.x(), 0.4f, 1e-6);
  EXPECT_NEAR(grey.z(), 0.4f, 1e-6);
}

class Looks : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = cad2skill::testing::FreshTestDir("cad2skill_look"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(Looks, ObjAndGlbMaterialsAndTexturesAreRead) {
  const Mesh box = cad2skill::testing::TexturedBox({0.06f, 0.04f, 0.03f});
  const cv::Mat label = cad2skill::testing::LabelTexture(64, 4);
  cad2skill::testing::WriteTexturedObj(dir_, "part", box, label);
  assets::LoadReport report;
  const Mesh obj = assets::LoadMesh(dir_ / "part.obj", {}, &report);
  ASSERT_EQ(report.materials.size(), 1u);
  EXPECT_TRUE(HasOwnMaterials(report));
  ASSERT_EQ(obj.triangle_materials.size(), obj.triangles.size());
  ASSERT_EQ(obj.uvs.size(), obj.positions.size());
  const ObjectLook look = LoadObjectLook(report, dir_ / "part.obj");
  ASSERT_EQ(look.parts.size(), 1u);
  ASSERT_NE(look.parts[0].base_color_map, nullptr);
  const Texture& t = *look.parts[0].base_color_map;
  EXPECT_EQ(t.width(), 64);
  // The image's top rows (the red band) are at v = 1: the texture's last rows; sRGB made linear.
  const float red = std::pow((210 / 255.f + 0.055f) / 1.055f, 2.4f);
  EXPECT_NEAR(t.Texel(0, 10, 63, 0), red, 1e-5);
  EXPECT_NEAR(t.Texel(0, 10, 0, 0), std::pow((20 / 255.f + 0.055f) / 1.055f, 2.4f), 1e-5);
  EXPECT_EQ(t.encoding(), TexelEncoding::kSrgb);
  EXPECT_EQ(t.level(0).at(10, 63, 0), 210);  // the file's byte, kept

  // The same texture embedded in a GLB gives the same texels.
  cad2skill::testing::GlbMaterial gm;
  gm.base_color_texture = label;
  gm.metallic = 0.25;
  gm.roughness = 0.75;
  cad2skill::testing::WriteGlb(dir_ / "part.glb", box, gm);
  assets::LoadReport glb_report;
  const Mesh glb = assets::LoadMesh(dir_ / "part.glb", {assets::Unit::kMetre}, &glb_report);
  ASSERT_EQ(glb_report.materials.size(), 1u);
  ASSERT_FALSE(glb_report.materials[0].textures.empty());
  EXPECT_TRUE(glb_report.materials[0].textures[0].embedded);
  const ObjectLook glb_look = LoadObjectLook(glb_report, dir_ / "part.glb");
  ASSERT_NE(glb_look.parts[0].base_color_map, nullptr);
  EXPECT_EQ(glb_look.parts[0].base_color_map->level(0), t.level(0));
  EXPECT_FLOAT_EQ(glb_look.parts[0].metallic, 0.25f);
  EXPECT_FLOAT_EQ(glb_look.parts[0].roughness, 0.75f);
  EXPECT_LT(glb_look.parts[0].alpha_cutoff, 0);  // OPAQUE: no alpha test
  // glTF's MASK: a cut-out at its cutoff.
  gm.alpha_mode = "MASK";
  gm.alpha_cutoff = 0.3;
  cad2skill::testing::WriteGlb(dir_ / "mask.glb", box, gm);
  assets::LoadReport mask_report;
  assets::LoadMesh(dir_ / "mask.glb", {assets::Unit::kMetre}, &mask_report);
  EXPECT_EQ(mask_report.materials[0].alpha_mode, "MASK");
  EXPECT_FLOAT_EQ(LoadObjectLook(mask_report, dir_ / "mask.glb").parts[0].alpha_cutoff, 0.3f);
  // glTF's v is flipped on import: the same UVs as the OBJ's.
  ASSERT_EQ(glb.uvs.size(), obj.uvs.size());
  for (std::size_t i = 0; i < glb.uvs.size(); ++i)
    EXPECT_NEAR((glb.uvs[i] - obj.uvs[i]).norm(), 0, 1e-6);

  // A missing texture is an error naming the material and the path, or a warning.
  std::filesystem::remove(dir_ / "part_color.png");
  try {
    LoadObjectLook(report, dir_ / "part.obj");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("material 'label'"));
    EXPECT_THAT(e.what(), HasSubstr("part_color.png"));
    EXPECT_THAT(e.what(), HasSubstr("not found"));
  }
  const ObjectLook flat = LoadObjectLook(report, dir_ / "part.obj", MissingTexture::kWarn);
  EXPECT_EQ(flat.parts[0].base_color_map, nullptr);
}

// A camera 1 m above the origin looking down (image x along world +x, image y along -y).
CameraIntrinsics DownCamera(int size, double f) {
  CameraIntrinsics cam;
  cam.width = cam.height = size;
  cam.fx = cam.fy = f;
  cam.cx = cam.cy = (size - 1) / 2.0;
  return cam;
}
Pose Above(double height) {
  return LookAt(Eigen::Vector3d(0, 0, height), Eigen::Vector3d::Zero(), 0.0);
}

// Where the ray through pixel (x, y) meets the plane z = 0, in the quad's UVs.
Eigen::Vector2f PredictedUv(const CameraIntrinsics& cam, const Pose& world_from_camera, int x,
                            int y, float size) {
  const Eigen::Vector3d d = world_from_camera.linear() * cam.Unproject(x, y, 1.0);
  const Eigen::Vector3d o = world_from_camera.translation();
  const Eigen::Vector3d p = o - d * (o.z() / d.z());
  return {static_cast<float>(p.x() / size + 0.5), static_cast<float>(p.y() / size + 0.5)};
}

RenderScene LitFromAbove() {
  RenderScene s;
  s.room = false;
  s.point_light = false;
  s.lights.ceiling_height_m = 3;
  s.lights.ceiling_half_extent_m = 1.5f;
  s.lights.ceiling_radiance = {1, 1, 1};
  s.lights.background = {0, 0, 0};
  return s;
}

TEST(LookRendering, ACheckerAtKnownUvsIsSeenAtThePredictedPixelsInBothRenderers) {
  // 8 x 8 cells of 8 texels; a cell is light when (cx + 2 cy) % 3 == 0 (no symmetry hides a flip).
  constexpr int kTexels = 64, kCell = 8;
  const Eigen::Vector3f light(0.8f, 0.5f, 0.2f), dark(0.1f, 0.2f, 0.4f);
  const auto is_light = [](int cx, int cy) { return (cx + 2 * cy) % 3 == 0; };
  Image<float> img(kTexels, kTexels, 3);
  for (int y = 0; y < kTexels; ++y)
    for (int x = 0; x < kTexels; ++x)
      for (int c = 0; c < 3; ++c)
        img.at(x, y, c) = (is_light(x / kCell, y / kCell) ? light : dark)[c];
  ObjectLook look;
  look.textures.push_back(std::make_unique<Texture>("checker", img, TexelEncoding::kSrgb));
  PartMaterial pm;
  pm.roughness = 1;
  pm.base_color_map = look.textures[0].get();
  look.parts.push_back(pm);
  constexpr float kSize = 0.4f;
  const Mesh quad = cad2skill::testing::TexturedQuad(kSize);
  RenderScene scene = LitFromAbove();
  SurfaceMaterial m;
  m.look = &look;
  m.specular = 0;
  scene.instances.push_back({0, Pose::Identity(), m});
  const CameraIntrinsics cam = DownCamera(128, 200);
  const Pose world_from_camera = Above(1.0);

  PathTracer tracer({&quad});
  tracer.SetScene(scene);
  RasterSettings rs;
  rs.shadows = false;
  rs.normals = true;
  Rasterizer raster({&quad}, rs);
  raster.SetScene(scene);
  RenderSettings settings;
  settings.spp = 16;
  const RenderResult p = tracer.Render(cam, world_from_camera, settings);
  const RenderResult r = raster.Render(cam, world_from_camera);

  // Pixels whose centre sees the quad at least one texel inside its border (the border's texels
  // blend with the opposite side's: repeat addressing).
  int inside = 0, same_ids = 0, predicted_p = 0, predicted_r = 0, same_albedo = 0;
  int colour_p = 0, colour_r = 0, same_colour = 0;
  double sum_light[2] = {0, 0}, sum_dark[2] = {0, 0};
  int n_light = 0, n_dark = 0;
  const auto lum = [](const Image<float>& c, int x, int y) {
    return 0.2126f * c.at(x, y, 0) + 0.7152f * c.at(x, y, 1) + 0.0722f * c.at(x, y, 2);
  };
  const float mid = 0.5f * (0.2126f * (light.x() + dark.x()) + 0.7152f * (light.y() + dark.y()) +
                            0.0722f * (light.z() + dark.z()));
  for (int pass = 0; pass < 2; ++pass) {
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        same_ids += pass == 0 && p.instance.at(x, y) == r.instance.at(x, y);
        const Eigen::Vector2f uv = PredictedUv(cam, world_from_camera, x, y, kSize);
        const float margin = 1.f / kTexels;
        if (uv.x() < margin || uv.x() > 1 - margin || uv.y() < margin || uv.y() > 1 - margin)
          continue;
        const bool want = is_light(static_cast<int>(uv.x() * kTexels) / kCell,
                                   static_cast<int>(uv.y() * kTexels) / kCell);
        if (pass == 0) {
          ++inside;
          const bool lp = lum(p.albedo, x, y) > mid, lr = lum(r.albedo, x, y) > mid;
          predicted_p += lp == want;
          predicted_r += lr == want;
          same_albedo += lp == lr;
          for (int k = 0; k < 2; ++k)
            (want ? sum_light : sum_dark)[k] += lum(k ? r.color : p.color, x, y);
          (want ? n_light : n_dark) += 1;
        } else {
          // The shaded colour, split halfway between the two cells' mean colours in each image.
          const double split_p = 0.5 * (sum_light[0] / n_light + sum_dark[0] / n_dark);
          const double split_r = 0.5 * (sum_light[1] / n_light + sum_dark[1] / n_dark);
          const bool cp = lum(p.color, x, y) > split_p, cr = lum(r.color, x, y) > split_r;
          colour_p += cp == want;
          colour_r += cr == want;
          same_colour += cp == cr;
        }
      }
    }
  }
  ASSERT_GT(inside, 5000);  // the quad covers 80 x 80 pixels
  EXPECT_GE(same_ids, 0.99 * cam.width * cam.height);
  EXPECT_GE(predicted_p, 0.99 * inside);
  EXPECT_GE(predicted_r, 0.99 * inside);
  EXPECT_GE(same_albedo, 0.99 * inside);
  EXPECT_GE(colour_p, 0.99 * inside);
  EXPECT_GE(colour_r, 0.99 * inside);
  EXPECT_GE(same_colour, 0.99 * inside);
  // A cell's centre has the texel's colour in both renderers (the rasterizer's texels are
  // half floats).
  const int cx = 64 + 5, cy = 64 + 5;  // inside one cell
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(p.albedo.at(cx, cy, c), r.albedo.at(cx, cy, c), 2e-3);

  // The instance's jitter, applied alike: a third of a turn of hue, less saturation.
  scene.instances[0].material.jitter.hue_shift = 2;
  scene.instances[0].material.jitter.saturation_scale = 0.7f;
  tracer.SetScene(scene);
  raster.SetScene(scene);
  const RenderResult pj = tracer.RenderIds(cam, world_from_camera);
  const RenderResult rj = raster.Render(cam, world_from_camera);
  const Eigen::Vector3f texel(p.albedo.at(cx, cy, 0), p.albedo.at(cx, cy, 1),
                              p.albedo.at(cx, cy, 2));
  const Eigen::Vector3f want = ApplyJitter(scene.instances[0].material.jitter, texel);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(pj.albedo.at(cx, cy, c), want[c], 1e-5);
    EXPECT_NEAR(rj.albedo.at(cx, cy, c), want[c], 3e-3);
  }
}

// The rasterizer draws each set of maps with a program of its own (the maps a material lacks
// are left out of it): every map, alone and all together, acts as its factor would. Constant
// maps against the same material with the map's value multiplied into its factor, lit by the
// ceiling and the point light (specular lobes show roughness and metallic).
TEST(LookRendering, EachMapActsInTheRasterizerAsItsValueInTheFactorWould) {
  ObjectLook look;
  const auto constant = [&](const char* name, const Eigen::Vector4f& v, int channels,
                            TexelEncoding encoding) {
    Image<float> img(4, 4, channels);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x)
        for (int c = 0; c < channels; ++c) img.at(x, y, c) = v[c];
    look.textures.push_back(std::make_unique<Texture>(name, img, encoding));
    return look.textures.back().get();
  };
  // Texels on the byte grid, so that the stored value is the one written (colour maps decoded
  // from sRGB: the reference reads the texel back).
  const auto byte = [](int b) { return static_cast<float>(b) / 255.f; };
  const Texture* base =
      constant("base", {byte(200), byte(120), byte(60), 1}, 3, TexelEncoding::kSrgb);
  const Texture* mr = constant("mr", {1, byte(77), byte(204), 1}, 3, TexelEncoding::kLinear);
  const Texture* metal = constant("metal", {byte(102), 0, 0, 1}, 3, TexelEncoding::kLinear);
  const Texture* rough = constant("rough", {byte(153), 0, 0, 1}, 3, TexelEncoding::kLinear);
  const Texture* flat = constant("normal", {byte(128), byte(128), 1, 1}, 3, TexelEncoding::kLinear);
  const Texture* glow =
      constant("glow", {byte(255), byte(128), byte(64), 1}, 3, TexelEncoding::kSrgb);
  const Texture* opaque = constant("opacity", {1, 1, 1, 1}, 3, TexelEncoding::kLinear);
  const auto texel = [](const Texture* t) { return t->Sample({0.5f, 0.5f}, 0.f); };

  PartMaterial factors;
  factors.base_color = {0.9f, 0.8f, 1.0f};
  factors.metallic = 1;
  factors.roughness = 0.9f;
  factors.emissive = {0.2f, 0.3f, 0.1f};
  struct Case {
    const char* what;
    PartMaterial with_maps, reference;
  };
  std::vector<Case> cases;
  const auto add = [&](const char* what, const std::function<void(PartMaterial&)>& map,
                       const std::function<void(PartMaterial&)>& fold) {
    Case c{what, factors, factors};
    map(c.with_maps);
    fold(c.reference);
    cases.push_back(c);
  };
  const auto base_map = [&](PartMaterial& m) { m.base_color_map = base; };
  const auto base_fold = [&](PartMaterial& m) {
    m.base_color = m.base_color.cwiseProduct(texel(base).head<3>());
  };
  const auto mr_map = [&](PartMaterial& m) { m.metallic_roughness_map = mr; };
  const auto mr_fold = [&](PartMaterial& m) {
    m.roughness *= texel(mr)[1];
    m.metallic *= texel(mr)[2];
  };
  const auto metal_map = [&](PartMaterial& m) { m.metallic_map = metal; };
  const auto metal_fold = [&](PartMaterial& m) { m.metallic *= texel(metal)[0]; };
  const auto rough_map = [&](PartMaterial& m) { m.roughness_map = rough; };
  const auto rough_fold = [&](PartMaterial& m) { m.roughness *= texel(rough)[0]; };
  const auto normal_map = [&](PartMaterial& m) { m.normal_map = flat; };
  const auto none = [](PartMaterial&) {};
  const auto glow_map = [&](PartMaterial& m) { m.emissive_map = glow; };
  const auto glow_fold = [&](PartMaterial& m) {
    m.emissive = m.emissive.cwiseProduct(texel(glow).head<3>());
  };
  const auto cut_map = [&](PartMaterial& m) {
    m.opacity_map = opaque;
    m.alpha_cutoff = 0.5f;
  };
  add("base colour", base_map, base_fold);
  add("metallic-roughness", mr_map, mr_fold);
  add("metallic", metal_map, metal_fold);
  add("roughness", rough_map, rough_fold);
  add("flat normal map", normal_map, none);
  add("emissive", glow_map, glow_fold);
  add("opaque opacity map", cut_map, none);
  add(
      "all seven",
      [&](PartMaterial& m) {
        base_map(m);
        mr_map(m);
        metal_map(m);
        rough_map(m);
        normal_map(m);
        glow_map(m);
        cut_map(m);
      },
      [&](PartMaterial& m) {
        // The same normal map (its texels, 128 / 255, tilt the normal by 0.2 degrees: enough to
        // move the sharp highlight this material has), the other six folded into the factors.
        normal_map(m);
        base_fold(m);
        mr_fold(m);
        metal_fold(m);
        rough_fold(m);
        glow_fold(m);
      });

  const Mesh quad = cad2skill::testing::TexturedQuad(0.4f);
  RenderScene scene = LitFromAbove();
  scene.point_light = true;
  scene.lights.point_position = {0.3f, -0.2f, 0.8f};
  scene.lights.point_intensity = {2, 2, 2};
  scene.lights.point_radius_m = 0.02f;
  RasterSettings rs;
  rs.normals = true;
  Rasterizer raster({&quad}, rs);
  const CameraIntrinsics cam = DownCamera(48, 100);
  const Pose world_from_camera = Above(1.0);
  const auto draw = [&](const PartMaterial& pm) {
    ObjectLook one;
    one.parts.push_back(pm);
    RenderScene s = scene;
    SurfaceMaterial m;
    m.look = &one;
    s.instances.push_back({0, Pose::Identity(), m});
    raster.SetScene(s);
    return raster.Render(cam, world_from_camera);
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const RenderResult got = draw(c.with_maps), want = draw(c.reference);
    int quad_pixels = 0;
    double worst = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        ASSERT_EQ(got.instance.at(x, y), want.instance.at(x, y));
        if (want.instance.at(x, y) == 0) continue;
        ++quad_pixels;
        for (int ch = 0; ch < 3; ++ch) {
          const double scale = std::max(1e-3f, std::abs(want.color.at(x, y, ch)));
          worst =
              std::max(worst, std::abs(got.color.at(x, y, ch) - want.color.at(x, y, ch)) / scale);
          EXPECT_NEAR(got.albedo.at(x, y, ch), want.albedo.at(x, y, ch), 3e-3);
        }
      }
    EXPECT_GT(quad_pixels, 400);
    EXPECT_LT(worst, 0.01);
  }
  // And the alpha test's program drops what the opacity map cuts away.
  PartMaterial cut = factors;
  cut.opacity_map = constant("clear", {0.2f, 0.2f, 0.2f, 1}, 3, TexelEncoding::kLinear);
  cut.alpha_cutoff = 0.5f;
  const RenderResult none_left = draw(cut);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) ASSERT_EQ(none_left.instance.at(x, y), 0);
}

TEST_F(Looks, AGltfMirrorReflectsTheCeilingLightWhereGeometrySaysItShould) {
  cad2skill::testing::GlbMaterial gm;
  gm.base_color = {0.9, 0.9, 0.9, 1};
  gm.metallic = 1;
  gm.roughness = 0;
  cad2skill::testing::WriteGlb(dir_ / "mirror.glb", cad2skill::testing::TexturedQuad(1.0f), gm);
  assets::LoadReport report;
  const Mesh mirror = assets::LoadMesh(dir_ / "mirror.glb", {assets::Unit::kMetre}, &report);
  ASSERT_EQ(report.materials.size(), 1u);
  EXPECT_EQ(report.materials[0].metallic, 1.0);
  EXPECT_EQ(report.materials[0].roughness, 0.0);
  const ObjectLook look = LoadObjectLook(report, dir_ / "mirror.glb");
  RenderScene scene = LitFromAbove();
  scene.lights.ceiling_half_extent_m = 0.6f;
  SurfaceMaterial m;
  m.look = &look;
  scene.instances.push_back({0, Pose::Identity(), m});
  PathTracer tracer({&mirror});
  tracer.SetScene(scene);
  const CameraIntrinsics cam = DownCamera(64, 100);
  RenderSettings settings;
  settings.spp = 16;
  const RenderResult p = tracer.Render(cam, Above(1.0), settings);
  // A ray from 1 m up reflected at x meets the ceiling 3 m up at 4 x: the light's 0.6 m
  // half-side is seen within 0.15 m of the centre, 15 pixels at f = 100. There the mirror shows
  // the light's radiance times Schlick's Fresnel (0.9 at normal incidence); beyond it, black.
  EXPECT_NEAR(p.albedo.at(32, 32, 0), 0.9, 1e-6);
  // Mean over the 16 x 16 pixels around the centre (a pixel's 16 samples pick the lobe they
  // sample by chance: 5% go to the diffuse lobe, which a metal has not).
  double centre = 0;
  for (int y = 24; y < 40; ++y)
    for (int x = 24; x < 40; ++x) centre += p.color.at(x, y, 1) / 256.0;
  EXPECT_NEAR(centre, 0.9, 0.02);
  EXPECT_LT(p.color.at(2, 2, 0), 0.02);
  EXPECT_LT(p.color.at(60, 32, 0), 0.02);
  int bright = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) bright += p.color.at(x, y, 0) > 0.45f;
  EXPECT_NEAR(bright, 30 * 30, 130);
}

TEST(LookRendering, ANormalMapOfAKnownTiltShadesLikeTheTiltedGeometry) {
  // Tangent-space normal (sin t, 0, cos t): tilted towards +u, which is world +x on the quad.
  const float tilt = 0.5f;
  const Eigen::Vector3f n(std::sin(tilt), 0, std::cos(tilt));
  Image<float> normal_texels(4, 4, 3);
  for (int i = 0; i < 16; ++i)
    for (int c = 0; c < 3; ++c) normal_texels.data()[i * 3 + c] = 0.5f * (n[c] + 1);
  ObjectLook mapped, plain;
  mapped.textures.push_back(std::make_unique<Texture>("normal", normal_texels));
  PartMaterial pm;
  pm.base_color = {0.7f, 0.7f, 0.7f};
  pm.roughness = 1;
  plain.parts.push_back(pm);
  pm.normal_map = mapped.textures[0].get();
  mapped.parts.push_back(pm);
  const Mesh quad = cad2skill::testing::TexturedQuad(0.4f);
  const auto scene_with = [&](const ObjectLook& look, double rotation) {
    RenderScene s;
    s.room = false;
    s.ceiling_light = false;
    s.lights.point_position = {2, 0, 3};
    s.lights.point_radius_m = 0.05f;
    s.lights.background = {0, 0, 0};
    SurfaceMaterial m;
    m.look = &look;
    m.specular = 0;
    Pose pose = Pose::Identity();
    pose.linear() = Eigen::AngleAxisd(rotation, Eigen::Vector3d::UnitY()).toRotationMatrix();
    s.instances.push_back({0, pose, m});
    return s;
  };
  const CameraIntrinsics cam = DownCamera(33, 100);
  const auto centre = [&](const Image<float>& c) {
    double sum = 0;
    for (int y = 14; y <= 18; ++y)
      for (int x = 14; x <= 18; ++x) sum += c.at(x, y, 0);
    return sum / 25;
  };
  PathTracer tracer({&quad}), instanced({&quad}, 0);
  RasterSettings rs;
  rs.shadows = false;
  rs.ambient = 0;
  Rasterizer raster({&quad}, rs);
  RenderSettings settings;
  settings.spp = 64;
  double values[3][3];  // renderer x {normal map, tilted geometry, flat}
  const std::pair<const ObjectLook*, double> cases[3] = {
      {&mapped, 0.0}, {&plain, tilt}, {&plain, 0.0}};
  for (int k = 0; k < 3; ++k) {
    const RenderScene s = scene_with(*cases[k].first, cases[k].second);
    tracer.SetScene(s);
    raster.SetScene(s);
    instanced.SetScene(s);
    values[0][k] = centre(tracer.Render(cam, Above(1.0), settings).color);
    values[1][k] = centre(raster.Render(cam, Above(1.0)).color);
    values[2][k] = centre(instanced.Render(cam, Above(1.0), settings).color);
  }
  // The path tracer with the scene's triangles in one BVH and as Embree instances.
  for (int renderer = 0; renderer < 3; ++renderer) {
    SCOPED_TRACE(renderer == 0 ? "path tracer" : renderer == 1 ? "rasterizer" : "instanced");
    EXPECT_NEAR(values[renderer][0] / values[renderer][1], 1.0, 0.03);
    // The light is 34 degrees off the vertical: the tilt turns the surface towards it, cosine
    // 0.83 -> 0.996; a map that did nothing would read as the flat quad.
    EXPECT_GT(values[renderer][0] / values[renderer][2], 1.15);
  }
}

TEST(LookRendering, ACutOutIsNotThereForRaysIdsMasksOrShadows) {
  // A quad whose texture's alpha is 0 on its left half (u < 0.5), drawn with a cut-out
  // material, against a quad of the right half only: the same ids, amodal mask and image.
  Image<float> texels(16, 16, 4);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      for (int c = 0; c < 3; ++c) texels.at(x, y, c) = 0.6f;
      texels.at(x, y, 3) = x < 8 ? 0.f : 1.f;
    }
  ObjectLook look;
  look.textures.push_back(std::make_unique<Texture>("cut", texels));
  PartMaterial pm;
  pm.roughness = 1;
  pm.base_color_map = look.textures[0].get();
  pm.alpha_cutoff = 0.5f;
  look.parts.push_back(pm);
  ObjectLook opaque_look;
  pm.alpha_cutoff = -1;
  opaque_look.parts.push_back(pm);
  const Mesh full = cad2skill::testing::TexturedQuad(0.4f);
  Mesh half = full;
  half.positions = {{0, -0.2f, 0}, {0.2f, -0.2f, 0}, {0.2f, 0.2f, 0}, {0, 0.2f, 0}};
  half.uvs = {{0.5f, 0}, {1, 0}, {1, 1}, {0.5f, 1}};
  const auto scene_of = [&](int mesh, const ObjectLook& l) {
    RenderScene s;
    SurfaceMaterial floor;
    floor.color_a = {0.5f, 0.5f, 0.5f};
    s.room_material = floor;
    s.lights.point_position = {0.15f, 0.05f, 0.8f};
    s.lights.point_radius_m = 0.05f;
    SurfaceMaterial m;
    m.look = &l;
    m.specular = 0;
    Pose pose = Pose::Identity();
    pose.translation() = Eigen::Vector3d(0, 0, 0.1);
    s.instances.push_back({mesh, pose, m});
    return s;
  };
  const RenderScene cut = scene_of(0, look), reference = scene_of(1, opaque_look),
                    uncut = scene_of(0, opaque_look);
  const CameraIntrinsics cam = DownCamera(96, 120);
  const Pose view = LookAt(Eigen::Vector3d(0.05, 0.02, 1.0), Eigen::Vector3d::Zero(), 0.0);
  const auto compare = [&](const RenderResult& a, const RenderResult& b,
                           const Image<std::uint8_t>& ma, const Image<std::uint8_t>& mb,
                           double* id_agree, double* mask_agree, double* colour_diff) {
    int ids = 0, masks = 0;
    double diff = 0, sum = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        ids += a.instance.at(x, y) == b.instance.at(x, y);
        masks += ma.at(x, y) == mb.at(x, y);
        for (int c = 0; c < 3; ++c) {
          diff += std::abs(a.color.at(x, y, c) - b.color.at(x, y, c));
          sum += b.color.at(x, y, c);
        }
      }
    const double n = cam.width * cam.height;
    *id_agree = ids / n;
    *mask_agree = masks / n;
    *colour_diff = diff / sum;
  };
  RenderSettings settings;
  settings.spp = 16;
  // The path tracer with the scene's triangles in one BVH and as Embree instances.
  for (int renderer = 0; renderer < 3; ++renderer) {
    SCOPED_TRACE(renderer == 0 ? "path tracer" : renderer == 1 ? "rasterizer" : "instanced");
    RenderResult r[3];
    Image<std::uint8_t> mask[3];
    const RenderScene* scenes[3] = {&cut, &reference, &uncut};
    for (int k = 0; k < 3; ++k) {
      if (renderer != 1) {
        PathTracer tracer({&full, &half}, renderer == 0 ? PathTracer::kFlatTriangles : 0);
        tracer.SetScene(*scenes[k]);
        r[k] = tracer.Render(cam, view, settings);
        mask[k] = tracer.RenderAmodalMask(0, cam, view);
      } else {
        Rasterizer raster({&full, &half});
        raster.SetScene(*scenes[k]);
        r[k] = raster.Render(cam, view);
        mask[k] = raster.RenderAmodalMask(0, cam, view);
      }
    }
    double ids, masks, colour;
    compare(r[0], r[1], mask[0], mask[1], &ids, &masks, &colour);
    EXPECT_GE(ids, 0.995);
    EXPECT_GE(masks, 0.995);
    EXPECT_LT(colour, 0.03);  // the floor under the hole is lit as if nothing were there
    // The same quad without the cut-out differs: its left half is there.
    compare(r[2], r[1], mask[2], mask[1], &ids, &masks, &colour);
    EXPECT_LT(ids, 0.95);
    EXPECT_LT(masks, 0.95);
  }
}

}  // namespace
}  // namespace cad2skill::render
