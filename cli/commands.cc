#include "cli/commands.h"

#include <cstdio>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "assets/mesh_loader.h"
#include "core/error.h"
#include "core/log.h"
#include "core/version.h"
#include "pipeline/drop_scenes.h"
#include "pipeline/project_config.h"
#include "pipeline/render_scenes.h"

namespace cad2skill::cli {

void ConfigFlags::Add(CLI::App& app, bool required) {
  auto* opt = app.add_option("--config", file, "YAML config file");
  if (required) opt->required();
  app.add_option("--set", overrides, "override a config value: key.path=value (repeatable)");
}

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
              const auto config = pipeline::LoadProjectConfig(*file, *overrides);
              if (!*quiet) {
                std::fputs(config.resolved_yaml.c_str(), stdout);
                std::fprintf(stderr, "%s: OK (%zu objects, config hash %s)\n", file->c_str(),
                             config.scene.objects.size(), config.hash.c_str());
              }
            };
          }};
}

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
            };
          }};
}

Command DropCommand() {
  return {"drop", "drop the config's objects into the room with Bullet: one JSON per scene",
          [](CLI::App& app) {
            auto flags = std::make_shared<ConfigFlags>();
            auto options = std::make_shared<pipeline::DropRunOptions>();
            options->jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
            flags->Add(app);
            app.add_option("--scenes", options->scenes, "number of scenes")->capture_default_str();
            app.add_option("--first-scene", options->first_scene, "index of the first scene")
                ->capture_default_str();
            app.add_option("--jobs,-j", options->jobs,
                           "worker threads (results do not depend "
                           "on it)")
                ->capture_default_str();
            app.add_option("--out", options->out, "output folder")->required();
            return [=] {
              const auto config = pipeline::LoadProjectConfig(flags->file, flags->overrides);
              const auto summary = pipeline::RunDrop(config, *options);
              std::printf("%d scene(s) in %s (%d written, %d already there)\n",
                          summary.written + summary.skipped, options->out.c_str(), summary.written,
                          summary.skipped);
            };
          }};
}

Command RenderCommand() {
  return {
      "render", "path-trace dropped scenes: images, depth and masks in the BOP layout",
      [](CLI::App& app) {
        auto flags = std::make_shared<ConfigFlags>();
        auto options = std::make_shared<pipeline::RenderRunOptions>();
        auto size = std::make_shared<std::string>();
        flags->Add(app, false);
        app.add_option("--scene", options->scenes,
                       "scene_NNNN.json file(s) from `drop`, or folder(s) of them")
            ->required()
            ->check(CLI::ExistingPath);
        app.add_option("--out", options->out, "output folder")->required();
        app.add_option("--views", options->views, "camera views per scene (default: config)");
        app.add_option("--spp", options->spp, "samples per pixel (default: config)");
        app.add_option("--size", *size, "image size WxH, e.g. 640x480 (default: config)");
        return [=] {
          if (!size->empty()) {
            int w = 0, h = 0;
            char x = 0;
            std::istringstream in(*size);
            if (!(in >> w >> x >> h) || x != 'x' || w <= 0 || h <= 0 || !in.eof()) {
              throw UsageError("--size: expected WxH with positive integers, got '" + *size + "'");
            }
            options->width = w;
            options->height = h;
          }
          render::RenderSetup setup;
          if (!flags->file.empty()) {
            setup = pipeline::LoadProjectConfig(flags->file, flags->overrides).render;
          } else if (!flags->overrides.empty()) {
            throw UsageError("--set needs --config");
          }
          const auto summary = pipeline::RunRender(setup, *options);
          std::printf("%d image(s) of %d scene(s) in %s (%d scene(s) already there)\n",
                      summary.images, summary.scenes, options->out.c_str(), summary.skipped);
        };
      }};
}

Command VersionCommand() {
  return {"version", "print the version",
          [](CLI::App&) { return [] { std::printf("cad2skill %s\n", kVersion); }; }};
}

}  // namespace cad2skill::cli
