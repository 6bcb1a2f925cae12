// Commands that check configs and meshes and make the dataset: validate-config, mesh-info, drop,
// render, generate, finalize.
#include "cli/commands.h"

#include <cstdio>
#include <thread>

#include <fmt/format.h>

#include "assets/mesh_loader.h"
#include "cli/flags.h"
#include "core/error.h"
#include "core/yaml_text.h"
#include "dataset/drop_scenes.h"
#include "dataset/generate.h"
#include "dataset/project_config.h"
#include "dataset/render_scenes.h"

namespace cad2skill::cli {

Command ValidateConfigCommand() {
  return {"validate-config", "check a config file strictly and print the resolved values",
          [](CLI::App& app) {
            auto file = std::make_shared<std::string>();
            auto overrides = std::make_shared<std::vector<std::string>>();
            auto quiet = std::make_shared<bool>(false);
            app.add_option("FILE", *file, "YAML config file")->required();
            app.add_option("--set", *overrides, "override a value: key.path=value");
            app.add_flag("--quiet,-q", *quiet, "print nothing when the config is valid");
            return [=] {
              const auto config = dataset::LoadProjectConfig(*file, *overrides);
              if (!*quiet) {
                std::fputs(config.resolved_yaml.c_str(), stdout);
                std::fprintf(stderr, "%s: OK (%zu objects, config hash %s)\n", file->c_str(),
                             config.scene.objects.size(), config.hash.c_str());
              }
            };
          }};
}

namespace {

// mesh-info's `materials:` list, in YAML like the lines before it (names and paths quoted).
void PrintMaterials(const std::vector<assets::MaterialInfo>& materials) {
  if (materials.empty()) {
    fmt::print("materials: []\n");
    return;
  }
  fmt::print("materials:\n");
  for (const auto& m : materials) {
    const auto& c = m.base_color;
    fmt::print(
        "  - name: {}\n    triangles: {}\n    base_color: [{:.6g}, {:.6g}, {:.6g}, {:.6g}]\n",
        YamlScalar(m.name), m.triangles, c[0], c[1], c[2], c[3]);
    if (m.metallic) fmt::print("    metallic: {:.6g}\n", *m.metallic);
    if (m.roughness) fmt::print("    roughness: {:.6g}\n", *m.roughness);
    fmt::print("    emissive: [{:.6g}, {:.6g}, {:.6g}]\n    opacity: {:.6g}\n", m.emissive[0],
               m.emissive[1], m.emissive[2], m.opacity);
    if (!m.alpha_mode.empty())
      fmt::print("    alpha_mode: {}\n    alpha_cutoff: {:.6g}\n", YamlScalar(m.alpha_mode),
                 m.alpha_cutoff);
    if (m.textures.empty()) {
      fmt::print("    textures: []\n");
      continue;
    }
    fmt::print("    textures:\n");
    for (const auto& t : m.textures)
      fmt::print("      - {{kind: {}, path: {}, embedded: {}, found: {}}}\n", t.kind,
                 YamlScalar(t.path), t.embedded, t.found);
  }
}

}  // namespace

Command MeshInfoCommand() {
  return {"mesh-info", "load a mesh or CAD file and print its size, triangles and topology",
          [](CLI::App& app) {
            auto file = std::make_shared<std::string>();
            auto unit = std::make_shared<std::string>("mm");
            auto recenter = std::make_shared<bool>(false);
            app.add_option("FILE", *file, "mesh or CAD file")->required();
            app.add_option("--unit", *unit, "units of the file: mm, cm, m or in")
                ->capture_default_str();
            app.add_flag("--recenter", *recenter, "move the bounding-box centre to the origin");
            return [=] {
              assets::LoadOptions options;
              options.unit = assets::ParseUnit(*unit);
              options.recenter = *recenter;
              assets::LoadReport report;
              const Mesh mesh = assets::LoadMesh(*file, options, &report);
              const AxisBox box = Bounds(mesh);
              fmt::print(
                  "file: {}\nformat: {}\nmeshes merged: {}\ntriangles: {}\nvertices: {}\n"
                  "size_m: [{:.6g}, {:.6g}, {:.6g}]\nmin_m: [{:.6g}, {:.6g}, {:.6g}]\n"
                  "closed: {}\nboundary_edges: {}\ndegenerate_removed: {}\n"
                  "volume_m3: {:.6g}\nnormals: {}\nuvs: {}\n",
                  *file, report.format, report.source_meshes, mesh.NumTriangles(),
                  mesh.positions.size(), box.Size().x(), box.Size().y(), box.Size().z(),
                  box.min.x(), box.min.y(), box.min.z(), report.boundary_edges == 0,
                  report.boundary_edges, report.degenerate_removed, SignedVolume(mesh),
                  !mesh.normals.empty(), !mesh.uvs.empty());
              PrintMaterials(report.materials);
            };
          }};
}

Command DropCommand() {
  return {"drop", "drop the config's objects into the room with Bullet: one JSON per scene",
          [](CLI::App& app) {
            auto flags = std::make_shared<ConfigFlags>();
            auto options = std::make_shared<dataset::DropRunOptions>();
            options->jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
            flags->Add(app);
            app.add_option("--scenes", options->scenes, "number of scenes")
                ->check(CLI::Range(1, kMaxScenes))
                ->capture_default_str();
            app.add_option("--first-scene", options->first_scene, "index of the first scene")
                ->check(CLI::Range(0, kMaxScenes))
                ->capture_default_str();
            app.add_option("--jobs,-j", options->jobs,
                           "worker threads (results do not depend "
                           "on it)")
                ->check(CLI::Range(1, 1024))
                ->capture_default_str();
            app.add_option("--out", options->out, "output folder")->required();
            return [=] {
              const auto config = dataset::LoadProjectConfig(flags->file, flags->overrides);
              const auto summary = dataset::RunDrop(config, *options);
              std::printf("%d scene(s) in %s (%d written, %d already there)\n",
                          summary.written + summary.skipped, options->out.c_str(), summary.written,
                          summary.skipped);
            };
          }};
}

Command RenderCommand() {
  return {"render",
          "render dropped scenes (path tracer or rasterizer): images, depth and masks, BOP layout",
          [](CLI::App& app) {
            auto flags = std::make_shared<ConfigFlags>();
            auto options = std::make_shared<dataset::RenderRunOptions>();
            flags->Add(app, false);
            app.add_option("--scene", options->scenes,
                           "scene_NNNN.json file(s) from `drop`, or folder(s) of them")
                ->required()
                ->check(CLI::ExistingPath);
            app.add_option("--out", options->out, "output folder")->required();
            const auto parse_overrides = AddRenderOverrideFlags(app, &options->render);
            return [=] {
              parse_overrides();
              render::RenderSetup setup;
              if (!flags->file.empty()) {
                setup = dataset::LoadProjectConfig(flags->file, flags->overrides).render;
              } else if (!flags->overrides.empty()) {
                throw UsageError("--set needs --config");
              }
              const auto summary = dataset::RunRender(setup, *options);
              std::printf("%d image(s) of %d scene(s) in %s (%d scene(s) already there)\n",
                          summary.images, summary.scenes, options->out.c_str(), summary.skipped);
            };
          }};
}

Command GenerateCommand() {
  return {"generate", "CAD objects to an Ultralytics YOLO-OBB dataset (drop, render, label)",
          [](CLI::App& app) {
            auto flags = std::make_shared<ConfigFlags>();
            auto options = std::make_shared<dataset::GenerateOptions>();
            auto shard = std::make_shared<std::string>();
            auto shard_count = std::make_shared<int>(0);
            flags->Add(app);
            app.add_option("--out", options->out, "dataset folder")->required();
            app.add_option("--scenes", options->scenes, "number of scenes (rooms)")
                ->required()
                ->check(CLI::Range(1, kMaxScenes));
            const auto parse_overrides = AddRenderOverrideFlags(app, &options->render);
            app.add_option("--shard", *shard,
                           "this process's share I/N (default: from SLURM_ARRAY_TASK_ID, "
                           "JOB_COMPLETION_INDEX or AWS_BATCH_JOB_ARRAY_INDEX, else 0/1)");
            app.add_option("--shard-count", *shard_count,
                           "N for a Kubernetes Indexed Job (JOB_COMPLETION_INDEX)");
            return [=] {
              parse_overrides();
              options->shard = dataset::ResolveShard(*shard, *shard_count);
              options->progress = true;
              const auto config = dataset::LoadProjectConfig(flags->file, flags->overrides);
              const auto s = dataset::RunGenerate(config, *options);
              std::printf("%d image(s) from %d scene(s) (%d already done) in %s\n", s.images,
                          s.scenes_done, s.scenes_skipped, options->out.c_str());
              if (s.finalized) {
                std::printf("dataset: %s/data.yaml\n", options->out.c_str());
              } else {
                std::printf("shard %d/%d done; run `cad2skill finalize %s` after the last one\n",
                            options->shard.index, options->shard.count, options->out.c_str());
              }
            };
          }};
}

Command FinalizeCommand() {
  return {"finalize", "write data.yaml and the report once every shard of `generate` is done",
          [](CLI::App& app) {
            auto out = std::make_shared<std::filesystem::path>();
            app.add_option("OUT", *out, "the dataset folder of `generate`")->required();
            return [=] {
              const auto s = dataset::FinalizeGenerated(*out);
              std::printf("%d scene(s): %d train and %d val image(s); %s/data.yaml\n", s.scenes,
                          s.train_images, s.val_images, out->c_str());
            };
          }};
}

}  // namespace cad2skill::cli
