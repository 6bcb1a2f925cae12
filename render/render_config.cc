#include "render/render_config.h"

#include <fmt/format.h>

#include "core/error.h"
#include "render/material.h"

namespace cad2skill::render {

RenderSetup ReadRenderSetup(ConfigNode& root) {
  RenderSetup s;
  {
    auto n = root.Map("render");
    auto& r = s.render;
    n.Read("renderer", &r.renderer, {"pathtrace", "raster"});
    n.Read("views", &r.views, Range::Closed(1, 100000));
    n.Read("spp", &r.spp, Range::Closed(1, 65536));
    n.Read("max_bounces", &r.max_bounces, Range::Closed(0, 64));
    n.Read("light_selection", &r.light_selection);
    n.Read("denoise", &r.denoise);
    n.Read("image_format", &r.image_format, {"jpg", "png"});
    n.Read("jpeg_quality", &r.jpeg_quality, Range::Closed(1, 100));
    n.Read("threads", &r.threads, Range::Closed(0, 1024));
    n.Read("depth_scale_m", &r.depth_scale_m, Range::Positive());
    n.Read("amodal_masks", &r.amodal_masks);
    n.Read("aovs", &r.aovs);
    n.Read("raster_shadows", &r.raster_shadows);
    n.Read("raster_ambient", &r.raster_ambient, Range::Closed(0, 10));
    auto d = n.Map("denoiser");
    d.Read("levels", &r.denoiser.levels, Range::Closed(0, 10));
    double v = r.denoiser.sigma_luminance;
    d.Read("sigma_luminance", &v, Range::Positive());
    r.denoiser.sigma_luminance = static_cast<float>(v);
    v = r.denoiser.sigma_normal;
    d.Read("sigma_normal", &v, Range::Positive());
    r.denoiser.sigma_normal = static_cast<float>(v);
    v = r.denoiser.sigma_depth;
    d.Read("sigma_depth", &v, Range::Positive());
    r.denoiser.sigma_depth = static_cast<float>(v);
    v = r.denoiser.sigma_albedo;
    d.Read("sigma_albedo", &v, Range::Positive());
    r.denoiser.sigma_albedo = static_cast<float>(v);
    d.Finish();
    n.Finish();
  }
  {
    auto n = root.Map("lights");
    auto& l = s.lights;
    n.Read("ceiling_strength", &l.ceiling_strength, Range::NonNegative());
    n.Read("ceiling_color", &l.ceiling_color, Range::Closed(0, 1));
    n.Read("ceiling_half_extent_m", &l.ceiling_half_extent_m, Range::Positive());
    n.Read("point_power_w", &l.point_power_w, Range::NonNegative());
    n.Read("point_radius_m", &l.point_radius_m, Range::Positive());
    n.Read("point_color", &l.point_color, Range::Closed(0, 1));
    n.Read("point_distance_m", &l.point_distance_m, Range::Positive());
    n.Read("point_elevation_deg", &l.point_elevation_deg, Range::Closed(-90, 90));
    n.Read("background", &l.background, Range::NonNegative());
    n.Finish();
  }
  {
    auto n = root.Map("materials");
    auto& m = s.materials;
    n.ReadPath("textures_dir", &m.textures_dir);
    n.Read("families", &m.families, ProceduralFamilyNames());
    n.Read("texture_probability", &m.texture_probability, Range::Closed(0, 1));
    n.Read("texture_scale_m", &m.texture_scale_m, Range::Positive());
    n.Read("object_roughness", &m.object_roughness, Range::Closed(0, 1));
    n.Read("object_specular", &m.object_specular, Range::Closed(0, 1));
    n.Read("object_metallic", &m.object_metallic, Range::Closed(0, 1));
    n.Read("color_jitter", &m.color_jitter, Range::Closed(0, 1));
    n.Read("file_hue_jitter", &m.file_hue_jitter, Range::Closed(0, 0.5));
    n.Read("file_saturation_jitter", &m.file_saturation_jitter, Range::Closed(0, 1));
    n.Read("file_value_jitter", &m.file_value_jitter, Range::Closed(0, 1));
    n.Read("file_roughness_jitter", &m.file_roughness_jitter, Range::Closed(0, 1));
    n.Read("file_metallic_jitter", &m.file_metallic_jitter, Range::Closed(0, 1));
    n.Read("file_replace_probability", &m.file_replace_probability, Range::Closed(0, 1));
    n.Finish();
  }
  {
    auto n = root.Map("camera");
    auto& c = s.camera;
    n.Read("width", &c.intrinsics.width, Range::Closed(1, 16384));
    n.Read("height", &c.intrinsics.height, Range::Closed(1, 16384));
    n.Read("fx", &c.intrinsics.fx, Range::Positive());
    n.Read("fy", &c.intrinsics.fy, Range::Positive());
    n.Read("cx", &c.intrinsics.cx);
    n.Read("cy", &c.intrinsics.cy);
    n.ReadPath("intrinsics_json", &c.intrinsics_json);
    if (!c.intrinsics_json.empty()) {
      try {
        c.intrinsics = ReadIntrinsicsJson(c.intrinsics_json);
      } catch (const Error& e) {
        n.Fail("intrinsics_json", e.what());
      }
    }
    n.Read("radius_m", &c.radius_m, Range::Positive());
    n.Read("elevation_deg", &c.elevation_deg, Range::Closed(-90, 90));
    n.Read("inplane_rot_deg", &c.inplane_rot_deg, Range::Closed(-180, 180));
    n.Read("min_distance_m", &c.min_distance_m, Range::NonNegative());
    n.Read("min_visible_instances", &c.min_visible_instances, Range::Closed(0, 100000));
    n.Read("min_visible_pixels", &c.min_visible_pixels, Range::Closed(1, 100000000));
    n.Read("max_tries", &c.max_tries, Range::Closed(1, 1000000));
    n.Read("poi_instances", &c.poi_instances, Range::Closed(1, 100000));
    n.Finish();
  }
  return s;
}

}  // namespace cad2skill::render
