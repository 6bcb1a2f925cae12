#include "render/rasterizer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "core/error.h"
#include "render/material.h"

namespace cad2skill::render {
namespace {

const char* kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
#if defined(LOOK) && (LOOK_MAPS & 16) != 0
layout(location = 3) in vec3 tangent_u;
layout(location = 4) in vec3 tangent_v;
out vec3 world_tangent_u;
out vec3 world_tangent_v;
#endif
uniform mat4 camera_from_object;
uniform mat4 clip_from_camera;
uniform mat4 world_from_object;
out vec3 world_position;
out vec3 world_normal;
out float camera_z;
out vec2 surface_uv;
#ifndef CEILING_SHADOWS
#define CEILING_SHADOWS 0
#endif
#if CEILING_SHADOWS
// Each ceiling shadow map's texture coordinates and depth of the surface point moved 3 mm
// along the normal towards the camera: affine in the position (orthographic maps), so
// computed here and interpolated instead of projected per pixel.
uniform mat4 ceiling_clip_from_world[4];
uniform vec3 camera_position;
out vec3 ceiling_map[4];
#endif
// The depth pre-pass (kDepthFragmentShader) and the shading programs compute the same depths.
invariant gl_Position;
void main() {
  vec4 c = camera_from_object * vec4(position, 1.0);
  camera_z = c.z;
  world_position = (world_from_object * vec4(position, 1.0)).xyz;
  world_normal = mat3(world_from_object) * normal;
#if defined(LOOK) && (LOOK_MAPS & 16) != 0
  world_tangent_u = mat3(world_from_object) * tangent_u;
  world_tangent_v = mat3(world_from_object) * tangent_v;
#endif
  surface_uv = uv;
#if CEILING_SHADOWS
  // A face's normal turned towards the camera, as the fragment shader's two-sided normal (the
  // camera is on one side of a face's plane, so its vertices agree).
  vec3 n = normalize(world_normal);
  if (dot(n, camera_position - world_position) < 0.0) n = -n;
  vec4 q = vec4(world_position + n * 0.003, 1.0);
  for (int k = 0; k < 4; ++k) ceiling_map[k] = (ceiling_clip_from_world[k] * q).xyz * 0.5 + 0.5;
#endif
  gl_Position = clip_from_camera * c;
}
)";

// Diffuse plus GGX specular as render/bsdf.h (Schlick Fresnel, separable Smith masking), lit by
// the point light (cube shadow map with PCF over the light's disc) and the ceiling's four
// quadrants (one orthographic shadow map each).
const char* kFragmentShader = R"(#version 450 core
in vec3 world_position;
in vec3 world_normal;
in float camera_z;
in vec2 surface_uv;
uniform uint instance_id;
uniform vec3 base_color;
uniform float roughness;
uniform float metallic;
uniform float specular;
#ifndef ROOM_TEXTURE
#define ROOM_TEXTURE 0
#endif
#ifndef POINT_SHADOWS
#define POINT_SHADOWS 0
#endif
#ifndef CEILING_SHADOWS
#define CEILING_SHADOWS 0
#endif
// What a frame does not use is compiled out, not skipped by a uniform (llvmpipe would run its
// texture fetches anyway): the room's baked texture (ROOM_TEXTURE, the room's program only),
// the point light's and the ceiling's shadow maps (POINT_SHADOWS, CEILING_SHADOWS).
uniform sampler2D room_texture;
#ifdef LOOK
// A mesh file's material (render::EvaluatePart): factors, the maps, and the instance's jitter.
// Compiled into programs of their own, one for each set of maps a material has (LOOK_MAPS, bit
// k for map k of Impl::LookMaps) and whether it has an alpha test (LOOK_ALPHA): llvmpipe runs every
// texture fetch a shader has, uniform branch or not, so a map a material lacks is left out of
// its program; the objects in a colour and the room have programs without LOOK.
#if (LOOK_MAPS & 16) != 0
in vec3 world_tangent_u;
in vec3 world_tangent_v;
#endif
uniform vec3 emissive;
uniform sampler2D base_color_map;
uniform sampler2D metallic_roughness_map;
uniform sampler2D metallic_map;
uniform sampler2D roughness_map;
uniform sampler2D normal_map;
uniform sampler2D emissive_map;
uniform sampler2D opacity_map;
uniform vec4 jitter;  // hue shift, saturation scale, value scale, roughness scale
uniform float metallic_offset;
uniform float alpha_cutoff;  // render::PartAlpha's test; negative: opaque
uniform float opacity;
uniform int opacity_alpha;  // the opacity map's alpha channel (else its first)
#endif
uniform vec2 uv_origin;
uniform vec2 uv_size;
uniform vec3 camera_position;
uniform int point_on;
uniform vec3 point_position;
uniform vec3 point_intensity;
uniform float point_radius;
uniform int ceiling_on;
uniform vec3 ceiling_radiance;
uniform vec3 ceiling_centers[4];
uniform float ceiling_sub_area;
uniform samplerCube point_shadow;
uniform sampler2DArray ceiling_shadow;  // depths, compared here (one texel: see below)
#if CEILING_SHADOWS
in vec3 ceiling_map[4];  // the vertex shader's
#endif
uniform vec3 ambient;
layout(location = 0) out vec4 color;
layout(location = 1) out uint id;
layout(location = 2) out float depth;
layout(location = 3) out vec4 normal_out;
layout(location = 4) out vec4 albedo_out;
const float PI = 3.14159265;

// x^5 by multiplications (llvmpipe's pow is an exp2 of a log2, several times the cost).
float Pow5(float x) {
  float x2 = x * x;
  return x2 * x2 * x;
}

float SmithG1(float nx, float a2) { return 2.0 * nx / (nx + sqrt(a2 + (1.0 - a2) * nx * nx)); }

#ifdef LOOK
// render::ApplyJitter: the hue turned, saturation and value scaled (HSV as core/color.h).
vec3 Jitter(vec3 rgb) {
  if (jitter.x == 0.0 && jitter.y == 1.0 && jitter.z == 1.0) return rgb;
  float value = max(rgb.r, max(rgb.g, rgb.b)), low = min(rgb.r, min(rgb.g, rgb.b));
  float chroma = value - low;
  float saturation = value > 0.0 ? chroma / value : 0.0;
  float hue = 0.0;
  if (chroma > 0.0) {
    if (value == rgb.r) hue = (rgb.g - rgb.b) / chroma;
    else if (value == rgb.g) hue = 2.0 + (rgb.b - rgb.r) / chroma;
    else hue = 4.0 + (rgb.r - rgb.g) / chroma;
  }
  hue += jitter.x;
  hue -= 6.0 * floor(hue / 6.0);
  saturation = clamp(saturation * jitter.y, 0.0, 1.0);
  float vv = clamp(value * jitter.z, 0.0, 1.0);
  int sector = min(int(hue), 5);
  float f = hue - float(sector), p = vv * (1.0 - saturation), q = vv * (1.0 - saturation * f),
        t = vv * (1.0 - saturation * (1.0 - f));
  if (sector == 0) return vec3(vv, t, p);
  if (sector == 1) return vec3(q, vv, p);
  if (sector == 2) return vec3(p, vv, t);
  if (sector == 3) return vec3(p, q, vv);
  if (sector == 4) return vec3(t, p, vv);
  return vec3(vv, p, q);
}
#endif

// BSDF times cos(n, l); the specular part separately.
vec3 Reflect(vec3 n, vec3 v, vec3 l, vec3 albedo, float rough, float metallic, out vec3 spec) {
  spec = vec3(0.0);
  float nl = dot(n, l);
  if (nl <= 0.0) return vec3(0.0);
  float nv = max(dot(n, v), 1e-4);
  vec3 h = normalize(v + l);
  float nh = max(dot(n, h), 0.0), vh = max(dot(v, h), 0.0);
  float a = max(1e-3, rough * rough), a2 = a * a;
  float dd = nh * nh * (a2 - 1.0) + 1.0;
  float D = a2 / (PI * dd * dd);
  vec3 f0 = mix(vec3(0.08 * specular), albedo, metallic);
  vec3 F = f0 + (1.0 - f0) * Pow5(1.0 - vh);
  spec = D * SmithG1(nv, a2) * SmithG1(nl, a2) * F / (4.0 * nv * nl) * nl;
  float fd = 0.08 * specular + (1.0 - 0.08 * specular) * Pow5(1.0 - nv);
  vec3 diffuse = albedo / PI * (1.0 - metallic) * (1.0 - fd) * nl;
  return diffuse + spec;
}

float PointVisibility(vec3 p, vec3 n) {
  vec3 q = p + n * 0.004;
  vec3 d = q - point_position;
  float dist = length(d);
  vec3 w = d / dist;
  vec3 t = normalize(abs(w.z) < 0.9 ? cross(w, vec3(0, 0, 1)) : cross(w, vec3(1, 0, 0)));
  vec3 b = cross(w, t);
  float r = 0.5 * point_radius / max(dist, 1e-3);
  float bias = 0.004 + 0.004 * dist;
  float visible = 0.0;
  const vec2 taps[4] = vec2[4](vec2(0.6, 0.2), vec2(-0.6, -0.2), vec2(-0.2, 0.6), vec2(0.2, -0.6));
  for (int i = 0; i < 4; ++i) {
    float stored = texture(point_shadow, w + r * (taps[i].x * t + taps[i].y * b)).r;
    visible += dist - bias <= stored ? 1.0 : 0.0;
  }
  return visible / 4.0;
}

// The texel under the point compared in the shader (texelFetch: llvmpipe's filtered, compared
// lookup cost three times as much); a texel is below a millimetre, smaller than a pixel at the
// demonstration's and the datasets' views, and the four quadrants together soften the edge.
#if CEILING_SHADOWS
float CeilingVisibility(int k) {
  vec3 s = ceiling_map[k];
  if (s.x <= 0.0 || s.x >= 1.0 || s.y <= 0.0 || s.y >= 1.0 || s.z >= 1.0) return 1.0;
  int size = textureSize(ceiling_shadow, 0).x;
  ivec2 t = clamp(ivec2(s.xy * float(size)), ivec2(0), ivec2(size - 1));
  return s.z - 0.002 <= texelFetch(ceiling_shadow, ivec3(t, k), 0).r ? 1.0 : 0.0;
}
#else
#define CeilingVisibility(k) 1.0
#endif

void main() {
  vec3 n = normalize(world_normal);
  vec3 v = normalize(camera_position - world_position);
  if (dot(n, v) < 0.0) n = -n;  // two-sided
  vec3 albedo = base_color;
  float rough = roughness;
  float metal = metallic;
  vec3 emission = vec3(0.0);
#if ROOM_TEXTURE
  {
    vec4 t = texture(room_texture, (surface_uv - uv_origin) / uv_size);
    albedo = t.rgb;
    rough = t.a;
  }
#endif
#ifdef LOOK
  {
#if LOOK_ALPHA
    {
      // render::PartAlpha at the base level.
      float a = opacity;
#if (LOOK_MAPS & 1) != 0
      a *= textureLod(base_color_map, surface_uv, 0.0).a;
#endif
#if (LOOK_MAPS & 64) != 0
      vec4 o = textureLod(opacity_map, surface_uv, 0.0);
      a *= opacity_alpha != 0 ? o.a : o.r;
#endif
      if (a < alpha_cutoff) discard;
    }
#endif
#if (LOOK_MAPS & 1) != 0
    albedo *= texture(base_color_map, surface_uv).rgb;
#endif
#if (LOOK_MAPS & 2) != 0
    {
      vec4 mr = texture(metallic_roughness_map, surface_uv);
      rough *= mr.g;
      metal *= mr.b;
    }
#endif
#if (LOOK_MAPS & 8) != 0
    rough *= texture(roughness_map, surface_uv).r;
#endif
#if (LOOK_MAPS & 4) != 0
    metal *= texture(metallic_map, surface_uv).r;
#endif
    albedo = Jitter(clamp(albedo, 0.0, 1.0));
    rough = clamp(rough * jitter.w, 0.0, 1.0);
    metal = clamp(metal + metallic_offset, 0.0, 1.0);
#if (LOOK_MAPS & 16) != 0
    {
      vec3 nt = 2.0 * texture(normal_map, surface_uv).rgb - 1.0;
      if (nt.z > 1e-3) {
        nt = normalize(nt);
        vec3 t = world_tangent_u - n * dot(n, world_tangent_u);
        vec3 b = world_tangent_v - n * dot(n, world_tangent_v);
        if (dot(t, t) > 0.0) {
          t = normalize(t);
          b = b - t * dot(t, b);
          if (dot(b, b) > 0.0) {
            vec3 np = normalize(t * nt.x + normalize(b) * nt.y + n * nt.z);
            if (dot(np, v) > 0.0) n = np;
          }
        }
      }
    }
#endif
    emission = emissive;
#if (LOOK_MAPS & 32) != 0
    emission *= texture(emissive_map, surface_uv).rgb;
#endif
  }
#endif
  vec3 radiance = emission + ambient * albedo / PI;
  vec3 spec_sum = vec3(0.0), spec;
  if (point_on != 0) {
    vec3 l = point_position - world_position;
    float d2 = max(dot(l, l), 1e-6);
#if POINT_SHADOWS
    float vis = PointVisibility(world_position, n);
#else
    float vis = 1.0;
#endif
    vec3 f =
        Reflect(n, v, l * inversesqrt(d2), albedo, rough, metal, spec) * point_intensity / d2 * vis;
    radiance += f;
    spec_sum += spec * point_intensity / d2 * vis;
  }
  if (ceiling_on != 0) {
    // Diffuse from each quadrant with its shadow; the broad specular lobe of the whole plane
    // once, from its centre, scaled by the quadrants' mean visibility.
    float fd = 0.08 * specular + (1.0 - 0.08 * specular) * Pow5(1.0 - max(dot(n, v), 1e-4));
    vec3 diffuse = albedo / PI * (1.0 - metal) * (1.0 - fd);
    float mean_vis = 0.0;
    vec3 centre = vec3(0.0);
    // The quadrants one by one with constant indices (a loop's index into the uniform arrays
    // cost llvmpipe a gather per lane).
#define CEILING_QUADRANT(k)                                                              \
  {                                                                                      \
    vec3 l = ceiling_centers[k] - world_position;                                        \
    float d2 = max(dot(l, l), 1e-6);                                                     \
    vec3 dir = l * inversesqrt(d2);                                                      \
    float vis = CeilingVisibility(k);                                                    \
    mean_vis += 0.25 * vis;                                                              \
    centre += 0.25 * ceiling_centers[k];                                                 \
    radiance += diffuse * max(dot(n, dir), 0.0) * ceiling_radiance * ceiling_sub_area *  \
                max(dir.z, 0.0) / d2 * vis;                                              \
  }
    CEILING_QUADRANT(0)
    CEILING_QUADRANT(1)
    CEILING_QUADRANT(2)
    CEILING_QUADRANT(3)
    vec3 l = centre - world_position;
    float d2 = max(dot(l, l), 1e-6);
    vec3 dir = l * inversesqrt(d2);
    Reflect(n, v, dir, albedo, rough, metal, spec);
    vec3 e = ceiling_radiance * 4.0 * ceiling_sub_area * max(dir.z, 0.0) / d2 * mean_vis;
    radiance += spec * e;
    spec_sum += spec * e;
  }
  color = vec4(radiance, dot(spec_sum, vec3(0.2126, 0.7152, 0.0722)));
  id = instance_id;
  depth = camera_z;
  normal_out = vec4(n, 0.0);
  albedo_out = vec4(albedo, 1.0);
}
)";

const char* kShadowVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;
uniform mat4 world_from_object;
uniform mat4 clip_from_world;
out vec3 world_position;
#ifdef ALPHA
layout(location = 2) in vec2 uv;
out vec2 surface_uv;
#endif
void main() {
  vec4 w = world_from_object * vec4(position, 1.0);
  world_position = w.xyz;
#ifdef ALPHA
  surface_uv = uv;
#endif
  gl_Position = clip_from_world * w;
}
)";

// Distance from the point light, for its cube map; the ceiling's maps only need depth. In the
// ALPHA program (instances with a cut-out material), holes cast no shadow (the main pass's test).
const char* kShadowFragmentShader = R"(#version 450 core
in vec3 world_position;
uniform vec3 light_position;
layout(location = 0) out float distance_out;
#ifdef ALPHA
in vec2 surface_uv;
uniform float alpha_cutoff;
uniform float opacity;
uniform int has_base_map;
uniform int has_opacity_map;
uniform int opacity_alpha;
uniform sampler2D base_map;
uniform sampler2D opacity_map;
#endif
void main() {
#ifdef ALPHA
  if (alpha_cutoff >= 0.0) {
    float a = opacity;
    if (has_base_map != 0) a *= textureLod(base_map, surface_uv, 0.0).a;
    if (has_opacity_map != 0) {
      vec4 o = textureLod(opacity_map, surface_uv, 0.0);
      a *= opacity_alpha != 0 ? o.a : o.r;
    }
    if (a < alpha_cutoff) discard;
  }
#endif
  distance_out = length(world_position - light_position);
}
)";

// The depth pre-pass: with kVertexShader, the depth of the nearest opaque surface of every
// pixel, so that the shading programs then shade each pixel once (GL_LEQUAL on equal depths)
// instead of every surface drawn before the nearest.
const char* kDepthFragmentShader = R"(#version 450 core
void main() {}
)";

GLuint Compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    std::array<char, 4096> log{};
    glGetShaderInfoLog(s, static_cast<GLsizei>(log.size()), nullptr, log.data());
    throw Error(std::string("rasterizer: shader does not compile: ") + log.data());
  }
  return s;
}

// `defines`: lines ("#define NAME VALUE\n") put after the #version line of both stages.
std::string WithDefines(const char* source, const std::string& defines) {
  std::string s = source;
  const std::size_t line = s.find('\n') + 1;
  return s.insert(line, defines);
}

GLuint Link(const char* vs_text, const char* fs_text, const std::string& defines = {}) {
  const std::string vs_source = WithDefines(vs_text, defines);
  const std::string fs_source = WithDefines(fs_text, defines);
  const GLuint vs = Compile(GL_VERTEX_SHADER, vs_source.c_str());
  const GLuint fs = Compile(GL_FRAGMENT_SHADER, fs_source.c_str());
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    std::array<char, 4096> log{};
    glGetProgramInfoLog(program, static_cast<GLsizei>(log.size()), nullptr, log.data());
    throw Error(std::string("rasterizer: shader program does not link: ") + log.data());
  }
  glDeleteShader(vs);
  glDeleteShader(fs);
  return program;
}

// Floats per vertex: position, normal, uv, the world directions of +u and +v.
constexpr int kVertexFloats = 14;

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei count = 0;
  float radius = 0;  // largest distance of a vertex from the mesh origin
  // The triangles of each of the file's materials, in one run of indices each.
  struct Part {
    std::uint32_t material = 0;
    GLsizei first = 0, count = 0;  // indices
  };
  std::vector<Part> parts;
};

// OpenGL view matrix (camera looks down -z) from eye, target and up.
Eigen::Matrix4f GlLookAt(const Eigen::Vector3f& eye, const Eigen::Vector3f& target,
                         const Eigen::Vector3f& up) {
  const Eigen::Vector3f f = (target - eye).normalized();
  const Eigen::Vector3f s = f.cross(up).normalized();
  const Eigen::Vector3f u = s.cross(f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Eigen::Matrix4f GlPerspective90(float n, float f) {
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = 1;
  p(1, 1) = 1;
  p(2, 2) = -(f + n) / (f - n);
  p(2, 3) = -2 * f * n / (f - n);
  p(3, 2) = -1;
  return p;
}

Eigen::Matrix4f GlOrtho(float half, float n, float f) {
  Eigen::Matrix4f p = Eigen::Matrix4f::Identity();
  p(0, 0) = 1 / half;
  p(1, 1) = 1 / half;
  p(2, 2) = -2 / (f - n);
  p(2, 3) = -(f + n) / (f - n);
  return p;
}

bool SameMaterial(const SurfaceMaterial& a, const SurfaceMaterial& b) {
  return a.pattern == b.pattern && a.color_a == b.color_a && a.color_b == b.color_b &&
         a.scale_m == b.scale_m && a.roughness_a == b.roughness_a &&
         a.roughness_b == b.roughness_b && a.seed == b.seed && a.texture == b.texture;
}

// The room's parts as the path tracer names them: floor, then walls at +x, -x, +y, -y. Each has
// its corners and the surface coordinates (metres) the path tracer evaluates materials at.
struct RoomPart {
  std::array<Eigen::Vector3f, 4> corners;
  Eigen::Vector3f normal;
  Eigen::Vector2f uv_origin, uv_size;
  int uv_axes[2];
};

std::vector<RoomPart> RoomParts(float h, float z) {
  std::vector<RoomPart> parts;
  parts.push_back({{{{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}}},
                   {0, 0, 1},
                   {-h, -h},
                   {2 * h, 2 * h},
                   {0, 1}});
  parts.push_back(
      {{{{h, -h, 0}, {h, h, 0}, {h, h, z}, {h, -h, z}}}, {-1, 0, 0}, {-h, 0}, {2 * h, z}, {1, 2}});
  parts.push_back({{{{-h, -h, 0}, {-h, h, 0}, {-h, h, z}, {-h, -h, z}}},
                   {1, 0, 0},
                   {-h, 0},
                   {2 * h, z},
                   {1, 2}});
  parts.push_back(
      {{{{-h, h, 0}, {h, h, 0}, {h, h, z}, {-h, h, z}}}, {0, -1, 0}, {-h, 0}, {2 * h, z}, {0, 2}});
  parts.push_back({{{{-h, -h, 0}, {h, -h, 0}, {h, -h, z}, {-h, -h, z}}},
                   {0, 1, 0},
                   {-h, 0},
                   {2 * h, z},
                   {0, 2}});
  return parts;
}

}  // namespace

struct Rasterizer::Impl {
  RasterSettings settings;
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  // The shading programs, one per key (Program), linked when first drawn; the depth pre-pass's;
  // the shadow maps' and their ALPHA variant (the cut-outs' alpha test).
  std::map<unsigned, GLuint> programs;
  GLuint depth_program = 0, shadow_program = 0, shadow_alpha_program = 0;
  std::vector<GpuMesh> meshes;
  std::vector<GpuMesh> room_parts;
  std::vector<RoomPart> room_geometry;
  std::vector<GLuint> room_textures;
  SurfaceMaterial baked_material;
  float baked_h = -1, baked_z = -1;
  RenderScene scene;
  bool has_scene = false;
  std::string name;
  int fb_width = 0, fb_height = 0;
  // What glReadPixels reads into, kept from frame to frame (no allocation and zeroing each).
  Image<float> read_rgba;
  Image<std::uint32_t> read_ids;
  GLuint fbo = 0, depth_rb = 0;
  std::array<GLuint, 5> targets{};  // colour, id, depth, normal, albedo
  // Shadow maps.
  GLuint cube_tex = 0, cube_depth_rb = 0, cube_fbo = 0;
  GLuint ceiling_tex = 0, ceiling_fbo = 0;
  std::array<Eigen::Matrix4f, 4> ceiling_clip_from_world;
  std::array<Eigen::Vector3f, 4> ceiling_centers;
  std::map<const Texture*, GLuint> textures;  // of the instances' looks
  GLuint white_texture = 0;                   // bound to the cut-out shadow pass's absent maps
  static constexpr int kLookUnit = 3;         // texture units 3-9: the look's maps

  void MakeCurrent() const {
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw Error("rasterizer: eglMakeCurrent failed");
  }

  GLint Loc(GLuint p, const char* n) const { return glGetUniformLocation(p, n); }

  GpuMesh Upload(const std::vector<float>& interleaved, const std::vector<unsigned>& indices) {
    GpuMesh m;
    glGenVertexArrays(1, &m.vao);
    glBindVertexArray(m.vao);
    glGenBuffers(1, &m.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
                 interleaved.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &m.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(indices.size() * sizeof(unsigned)), indices.data(),
                 GL_STATIC_DRAW);
    constexpr GLsizei kStride = kVertexFloats * sizeof(float);
    const std::pair<int, int> attributes[] = {{3, 0}, {3, 3}, {2, 6}, {3, 8}, {3, 11}};
    for (GLuint a = 0; a < 5; ++a) {
      glEnableVertexAttribArray(a);
      glVertexAttribPointer(a, attributes[a].first, GL_FLOAT, GL_FALSE, kStride,
                            reinterpret_cast<void*>(attributes[a].second * sizeof(float)));
    }
    glBindVertexArray(0);
    m.count = static_cast<GLsizei>(indices.size());
    for (std::size_t i = 0; i + kVertexFloats - 1 < interleaved.size(); i += kVertexFloats)
      m.radius = std::max(
          m.radius, Eigen::Vector3f(interleaved[i], interleaved[i + 1], interleaved[i + 2]).norm());
    return m;
  }

  // Flat-shaded copy (face normals), so the colour matches the path tracer's geometric normals;
  // with the mesh's UVs and each face's +u and +v directions (the path tracer's
  // SetTextureFrame), its triangles grouped by material.
  GpuMesh UploadMesh(const Mesh& mesh) {
    const bool uvs = mesh.uvs.size() == mesh.positions.size();
    const bool by_material = mesh.triangle_materials.size() == mesh.triangles.size();
    std::vector<std::size_t> order(mesh.triangles.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    if (by_material)
      std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
        return mesh.triangle_materials[x] < mesh.triangle_materials[y];
      });
    std::vector<float> v;
    std::vector<unsigned> idx;
    std::vector<GpuMesh::Part> parts;
    v.reserve(mesh.triangles.size() * 3 * kVertexFloats);
    for (const std::size_t k : order) {
      const Eigen::Vector3i& t = mesh.triangles[k];
      const std::uint32_t material = by_material ? mesh.triangle_materials[k] : 0;
      if (parts.empty() || parts.back().material != material)
        parts.push_back({material, static_cast<GLsizei>(idx.size()), 0});
      parts.back().count += 3;
      const Eigen::Vector3f p[3] = {mesh.positions[static_cast<std::size_t>(t[0])],
                                    mesh.positions[static_cast<std::size_t>(t[1])],
                                    mesh.positions[static_cast<std::size_t>(t[2])]};
      Eigen::Vector2f uv[3] = {Eigen::Vector2f::Zero(), Eigen::Vector2f::Zero(),
                               Eigen::Vector2f::Zero()};
      if (uvs)
        for (int i = 0; i < 3; ++i) uv[i] = mesh.uvs[static_cast<std::size_t>(t[i])];
      Eigen::Vector3f n = (p[1] - p[0]).cross(p[2] - p[0]);
      if (n.squaredNorm() > 0) n.normalize();
      const UvFrame frame = TriangleUvFrame(p[0], p[1], p[2], uv[0], uv[1], uv[2]);
      const Eigen::Vector3f& tu = frame.du;
      const Eigen::Vector3f& tv = frame.dv;
      for (int i = 0; i < 3; ++i) {
        v.insert(v.end(), {p[i].x(), p[i].y(), p[i].z(), n.x(), n.y(), n.z(), uv[i].x(), uv[i].y(),
                           tu.x(), tu.y(), tu.z(), tv.x(), tv.y(), tv.z()});
        idx.push_back(static_cast<unsigned>(idx.size()));
      }
    }
    GpuMesh m = Upload(v, idx);
    m.parts = std::move(parts);
    return m;
  }

  // The instances' textures on the GPU: the same bytes, level by level, the path tracer filters
  // (no glGenerateMipmap), one copy per texture.
  GLuint TextureOf(const Texture& t) {
    if (auto it = textures.find(&t); it != textures.end()) return it->second;
    GLuint tex = 0;
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    const bool srgb = t.encoding() == TexelEncoding::kSrgb;
    glTexStorage2D(GL_TEXTURE_2D, t.levels(), srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8, t.width(),
                   t.height());
    std::vector<std::uint8_t> rgba;
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (int l = 0; l < t.levels(); ++l) {
      const Image<std::uint8_t>& img = t.level(l);
      const std::size_t n = static_cast<std::size_t>(img.width()) * img.height();
      rgba.assign(n * 4, 0);
      for (std::size_t i = 0; i < n; ++i) {
        rgba[i * 4 + 3] = 255;
        for (int c = 0; c < img.channels(); ++c)
          rgba[i * 4 + c] = img.data()[i * img.channels() + c];
      }
      glTexSubImage2D(GL_TEXTURE_2D, l, 0, 0, img.width(), img.height(), GL_RGBA, GL_UNSIGNED_BYTE,
                      rgba.data());
    }
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    textures.emplace(&t, tex);
    return tex;
  }

  GpuMesh UploadRoomPart(const RoomPart& part) {
    std::vector<float> v;
    for (const auto& c : part.corners) {
      v.insert(v.end(), {c.x(), c.y(), c.z(), part.normal.x(), part.normal.y(), part.normal.z(),
                         c[part.uv_axes[0]], c[part.uv_axes[1]], 0.f, 0.f, 0.f, 0.f, 0.f, 0.f});
    }
    return Upload(v, {0, 1, 2, 0, 2, 3});
  }

  // Albedo (rgb) and roughness (a) of the room material over one part, evaluated at texel
  // centres by the path tracer's material code.
  GLuint BakeRoomTexture(const SurfaceMaterial& m, const RoomPart& part, int size_along_floor) {
    const bool constant = m.pattern == Pattern::kConstant;
    const float texel_m = part.uv_size.x() / static_cast<float>(size_along_floor);
    const int w = constant ? 1 : std::max(1, static_cast<int>(part.uv_size.x() / texel_m));
    const int h = constant ? 1 : std::max(1, static_cast<int>(part.uv_size.y() / texel_m));
    std::vector<float> texels(static_cast<std::size_t>(w) * h * 4);
    const auto rows = [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y) {
        for (int x = 0; x < w; ++x) {
          const Eigen::Vector2f uv =
              part.uv_origin +
              Eigen::Vector2f((static_cast<float>(x) + 0.5f) / w * part.uv_size.x(),
                              (static_cast<float>(y) + 0.5f) / h * part.uv_size.y());
          const SurfacePoint sp = Evaluate(m, uv);
          float* t = &texels[(static_cast<std::size_t>(y) * w + x) * 4];
          t[0] = sp.bsdf.base_color.x();
          t[1] = sp.bsdf.base_color.y();
          t[2] = sp.bsdf.base_color.z();
          t[3] = sp.bsdf.roughness;
        }
      }
    };
    std::thread half(rows, 0, h / 2);
    rows(h / 2, h);
    half.join();
    GLuint tex = 0;
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    const int levels = 1 + static_cast<int>(std::floor(std::log2(std::max(w, h))));
    glTexStorage2D(GL_TEXTURE_2D, levels, GL_RGBA16F, w, h);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RGBA, GL_FLOAT, texels.data());
    glGenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    return tex;
  }

  void EnsureFramebuffer(int w, int h) {
    if (w == fb_width && h == fb_height && fbo) return;
    if (fbo) {
      glDeleteFramebuffers(1, &fbo);
      glDeleteTextures(static_cast<GLsizei>(targets.size()), targets.data());
      glDeleteRenderbuffers(1, &depth_rb);
    }
    const GLenum formats[5] = {GL_RGBA32F, GL_R32UI, GL_R32F, GL_RGBA16F, GL_RGBA16F};
    glGenTextures(static_cast<GLsizei>(targets.size()), targets.data());
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    GLenum bufs[5];
    for (int i = 0; i < 5; ++i) {
      glBindTexture(GL_TEXTURE_2D, targets[static_cast<std::size_t>(i)]);
      glTexStorage2D(GL_TEXTURE_2D, 1, formats[i], w, h);
      bufs[i] = static_cast<GLenum>(GL_COLOR_ATTACHMENT0 + i);
      glFramebufferTexture2D(GL_FRAMEBUFFER, bufs[i], GL_TEXTURE_2D,
                             targets[static_cast<std::size_t>(i)], 0);
    }
    glGenRenderbuffers(1, &depth_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
    // Depth, and a stencil that lets the first surface drawn at the pre-pass's depth shade a
    // pixel (DrawDepth).
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH32F_STENCIL8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                              depth_rb);
    // Normals and albedo are drawn only when asked for: five targets cost llvmpipe a third more.
    if (!settings.normals) bufs[3] = bufs[4] = GL_NONE;
    glDrawBuffers(5, bufs);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw Error(fmt::format("rasterizer: framebuffer {}x{} is incomplete", w, h));
    fb_width = w;
    fb_height = h;
  }

  void CreateShadowTargets() {
    const int cs = settings.point_shadow_size;
    glGenTextures(1, &cube_tex);
    glBindTexture(GL_TEXTURE_CUBE_MAP, cube_tex);
    glTexStorage2D(GL_TEXTURE_CUBE_MAP, 1, GL_R32F, cs, cs);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    for (GLenum p : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
      glTexParameteri(GL_TEXTURE_CUBE_MAP, p, GL_CLAMP_TO_EDGE);
    glGenRenderbuffers(1, &cube_depth_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, cube_depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, cs, cs);
    glGenFramebuffers(1, &cube_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, cube_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, cube_depth_rb);

    const int ss = settings.ceiling_shadow_size;
    glGenTextures(1, &ceiling_tex);
    glBindTexture(GL_TEXTURE_2D_ARRAY, ceiling_tex);
    glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_DEPTH_COMPONENT32F, ss, ss, 4);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glGenFramebuffers(1, &ceiling_fbo);
  }

  // The instances only, for shadow passes: the room is convex, so it shadows nothing of
  // itself from a light inside it (the ceiling's quadrants are treated the same).
  void DrawGeometry(const Eigen::Matrix4f& clip_from_world) {
    glUniformMatrix4fv(Loc(shadow_program, "clip_from_world"), 1, GL_FALSE, clip_from_world.data());
    const GLint wfo = Loc(shadow_program, "world_from_object");
    bool cut_outs = false;
    for (const auto& inst : scene.instances) {
      if (inst.material.look && HasCutOut(*inst.material.look)) {
        cut_outs = true;
        continue;
      }
      const Eigen::Matrix4f m = inst.world_from_object.matrix().cast<float>();
      glUniformMatrix4fv(wfo, 1, GL_FALSE, m.data());
      const GpuMesh& g = meshes[static_cast<std::size_t>(inst.mesh)];
      glBindVertexArray(g.vao);
      glDrawElements(GL_TRIANGLES, g.count, GL_UNSIGNED_INT, nullptr);
    }
    if (cut_outs) DrawCutOutGeometry(clip_from_world);
  }

  // The instances with a cut-out material, one run per material with its alpha test (the
  // ALPHA program), for a shadow pass.
  void DrawCutOutGeometry(const Eigen::Matrix4f& clip_from_world) {
    const GLuint p = shadow_alpha_program;
    glUseProgram(p);
    glUniformMatrix4fv(Loc(p, "clip_from_world"), 1, GL_FALSE, clip_from_world.data());
    glUniform3fv(Loc(p, "light_position"), 1, scene.lights.point_position.data());
    glUniform1i(Loc(p, "base_map"), kLookUnit);
    glUniform1i(Loc(p, "opacity_map"), kLookUnit + 6);
    for (const auto& inst : scene.instances) {
      const ObjectLook* look = inst.material.look;
      if (!look || !HasCutOut(*look)) continue;
      const Eigen::Matrix4f m = inst.world_from_object.matrix().cast<float>();
      glUniformMatrix4fv(Loc(p, "world_from_object"), 1, GL_FALSE, m.data());
      const GpuMesh& g = meshes[static_cast<std::size_t>(inst.mesh)];
      glBindVertexArray(g.vao);
      for (const GpuMesh::Part& part : g.parts) {
        const PartMaterial& pm =
            look->parts[part.material < look->parts.size() ? part.material : 0];
        glUniform1f(Loc(p, "alpha_cutoff"), pm.alpha_cutoff);
        glUniform1f(Loc(p, "opacity"), pm.opacity);
        glUniform1i(Loc(p, "has_base_map"), pm.base_color_map ? 1 : 0);
        glUniform1i(Loc(p, "has_opacity_map"), pm.opacity_map ? 1 : 0);
        glUniform1i(Loc(p, "opacity_alpha"),
                    pm.opacity_map && pm.opacity_map->channels() == 4 ? 1 : 0);
        glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + kLookUnit));
        glBindTexture(GL_TEXTURE_2D,
                      pm.base_color_map ? TextureOf(*pm.base_color_map) : white_texture);
        glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + kLookUnit + 6));
        glBindTexture(GL_TEXTURE_2D, pm.opacity_map ? TextureOf(*pm.opacity_map) : white_texture);
        DrawPartTriangles(part);
      }
    }
    glActiveTexture(GL_TEXTURE0);
    glUseProgram(shadow_program);
  }

  static bool HasCutOut(const ObjectLook& look) {
    return std::any_of(look.parts.begin(), look.parts.end(),
                       [](const PartMaterial& p) { return p.alpha_cutoff >= 0; });
  }

  void RenderShadows() {
    glUseProgram(shadow_program);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    const Lights& L = scene.lights;
    if (scene.point_light) {
      const int cs = settings.point_shadow_size;
      glBindFramebuffer(GL_FRAMEBUFFER, cube_fbo);
      glViewport(0, 0, cs, cs);
      glUniform3fv(Loc(shadow_program, "light_position"), 1, L.point_position.data());
      const Eigen::Vector3f dirs[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                       {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
      const Eigen::Vector3f ups[6] = {{0, -1, 0}, {0, -1, 0}, {0, 0, 1},
                                      {0, 0, -1}, {0, -1, 0}, {0, -1, 0}};
      const Eigen::Matrix4f proj = GlPerspective90(0.01f, 50.f);
      const GLenum draw = GL_COLOR_ATTACHMENT0;
      for (int f = 0; f < 6; ++f) {
        glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0,
                               static_cast<GLenum>(GL_TEXTURE_CUBE_MAP_POSITIVE_X + f), cube_tex,
                               0);
        glDrawBuffers(1, &draw);
        const float far_value[4] = {1e9f, 0, 0, 0};
        glClearBufferfv(GL_COLOR, 0, far_value);
        glClear(GL_DEPTH_BUFFER_BIT);
        DrawGeometry(proj * GlLookAt(L.point_position, L.point_position + dirs[f], ups[f]));
      }
    }
    if (scene.ceiling_light) {
      // Orthographic maps around the instances' bounding sphere (the room casts no shadow
      // from the ceiling onto itself).
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
      for (const auto& inst : scene.instances) {
        const float r = meshes[static_cast<std::size_t>(inst.mesh)].radius;
        const Eigen::Vector3f c = inst.world_from_object.translation().cast<float>();
        lo = lo.cwiseMin(c - Eigen::Vector3f::Constant(r));
        hi = hi.cwiseMax(c + Eigen::Vector3f::Constant(r));
      }
      if (scene.instances.empty()) lo = hi = Eigen::Vector3f::Zero();
      const Eigen::Vector3f centre = 0.5f * (lo + hi);
      const float radius = std::max(0.05f, 0.5f * (hi - lo).norm() * 1.05f);
      const int ss = settings.ceiling_shadow_size;
      glBindFramebuffer(GL_FRAMEBUFFER, ceiling_fbo);
      glViewport(0, 0, ss, ss);
      glDrawBuffer(GL_NONE);
      const float q = 0.5f * L.ceiling_half_extent_m;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3f c((k & 1) ? q : -q, (k & 2) ? q : -q, L.ceiling_height_m);
        ceiling_centers[static_cast<std::size_t>(k)] = c;
        const Eigen::Vector3f dir = (c - centre).normalized();
        const Eigen::Vector3f eye = centre + dir * (radius + 0.1f);
        const Eigen::Vector3f up =
            std::abs(dir.z()) > 0.99f ? Eigen::Vector3f(0, 1, 0) : Eigen::Vector3f(0, 0, 1);
        const Eigen::Matrix4f m =
            GlOrtho(radius, 0.0f, 2 * radius + 0.2f) * GlLookAt(eye, centre, up);
        ceiling_clip_from_world[static_cast<std::size_t>(k)] = m;
        glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, ceiling_tex, 0, k);
        glClear(GL_DEPTH_BUFFER_BIT);
        DrawGeometry(m);
      }
    }
  }

  // Instance k of the scene; no scene or a k out of range is an error.
  const RenderInstance& Instance(int k) const {
    if (!has_scene) throw Error("rasterizer: no scene set");
    if (k < 0 || k >= static_cast<int>(scene.instances.size()))
      throw Error(fmt::format("rasterizer: instance {} out of range", k));
    return scene.instances[static_cast<std::size_t>(k)];
  }

  // OpenCV pinhole to clip space: pixel centre (u, v) lands at window (u + 0.5, v + 0.5), so
  // GL's bottom-up rows read back as image rows top-down with no flip.
  static Eigen::Matrix4f ClipFromCamera(const CameraIntrinsics& cam) {
    const double n = 0.01, f = 100.0, W = cam.width, H = cam.height;
    Eigen::Matrix4f P = Eigen::Matrix4f::Zero();
    P(0, 0) = static_cast<float>(2 * cam.fx / W);
    P(0, 2) = static_cast<float>(2 * (cam.cx + 0.5) / W - 1);
    P(1, 1) = static_cast<float>(2 * cam.fy / H);
    P(1, 2) = static_cast<float>(2 * (cam.cy + 0.5) / H - 1);
    P(2, 2) = static_cast<float>((f + n) / (f - n));
    P(2, 3) = static_cast<float>(-2 * f * n / (f - n));
    P(3, 2) = 1;
    return P;
  }

  // Draws the scene (or one instance) into the framebuffer.
  void Draw(const CameraIntrinsics& cam, const Pose& world_from_camera, int only_instance) {
    if (!has_scene) throw Error("rasterizer: no scene set");
    MakeCurrent();
    const bool shadows = settings.shadows && only_instance < 0;
    if (shadows) RenderShadows();
    EnsureFramebuffer(cam.width, cam.height);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, cam.width, cam.height);
    const float zero[4] = {0, 0, 0, 0};
    const GLuint zero_id[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
    glClearBufferuiv(GL_COLOR, 1, zero_id);
    for (int i = 2; i < (settings.normals ? 5 : 3); ++i) glClearBufferfv(GL_COLOR, i, zero);
    glClearStencil(0);
    glClear(GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    const Eigen::Matrix4f P = ClipFromCamera(cam);
    const Pose camera_from_world = world_from_camera.inverse();
    if (only_instance < 0) DrawDepth(P, camera_from_world);
    // The frame's lights and shadows, in every program's key.
    const unsigned light_bits = (shadows && scene.point_light ? kPointBit : 0u) |
                                (shadows && scene.ceiling_light ? kCeilingBit : 0u);
    // Every uniform a frame needs, then with the program of its key the room (look_key -2),
    // the objects in a colour (-1), or the parts of the objects with a file's look whose
    // material has that LookKey.
    const auto draw_with = [&](int look_key) {
      const bool looks = look_key >= 0;
      const GLuint prog = Program(light_bits | (looks ? kLookBit | static_cast<unsigned>(look_key)
                                                      : (look_key == -2 ? kRoomBit : 0u)));
      glUseProgram(prog);
      const auto loc = [&](const char* uniform) { return Loc(prog, uniform); };
      glUniformMatrix4fv(loc("clip_from_camera"), 1, GL_FALSE, P.data());
      const Eigen::Vector3f cam_pos = world_from_camera.translation().cast<float>();
      glUniform3fv(loc("camera_position"), 1, cam_pos.data());
      const Lights& L = scene.lights;
      glUniform3fv(loc("point_position"), 1, L.point_position.data());
      glUniform3fv(loc("point_intensity"), 1, L.point_intensity.data());
      glUniform1f(loc("point_radius"), L.point_radius_m);
      glUniform1i(loc("point_on"), scene.point_light ? 1 : 0);
      glUniform3fv(loc("ceiling_radiance"), 1, L.ceiling_radiance.data());
      const float q = 0.5f * L.ceiling_half_extent_m;
      for (int k = 0; k < 4; ++k)
        ceiling_centers[static_cast<std::size_t>(k)] =
            Eigen::Vector3f((k & 1) ? q : -q, (k & 2) ? q : -q, L.ceiling_height_m);
      glUniform3fv(loc("ceiling_centers[0]"), 4, ceiling_centers[0].data());
      glUniform1f(loc("ceiling_sub_area"), L.ceiling_half_extent_m * L.ceiling_half_extent_m);
      glUniform1i(loc("ceiling_on"), scene.ceiling_light ? 1 : 0);
      glUniformMatrix4fv(loc("ceiling_clip_from_world[0]"), 4, GL_FALSE,
                         ceiling_clip_from_world[0].data());
      // Ambient: a fraction of the direct irradiance at the floor's centre.
      Eigen::Vector3f e = Eigen::Vector3f::Zero();
      if (scene.ceiling_light) {
        const float h = L.ceiling_height_m, a = L.ceiling_half_extent_m;
        e += L.ceiling_radiance * (4 * a * a) / (h * h + a * a);
      }
      if (scene.point_light) {
        const Eigen::Vector3f l = L.point_position;
        const float d2 = std::max(l.squaredNorm(), 1e-6f);
        e += L.point_intensity * std::max(l.z(), 0.f) / std::sqrt(d2) / d2;
      }
      const Eigen::Vector3f ambient = settings.ambient * e;
      glUniform3fv(loc("ambient"), 1, ambient.data());
      glUniform1i(loc("room_texture"), 0);
      glUniform1i(loc("point_shadow"), 1);
      glUniform1i(loc("ceiling_shadow"), 2);
      glActiveTexture(GL_TEXTURE1);
      glBindTexture(GL_TEXTURE_CUBE_MAP, cube_tex);  // read only by programs with shadows
      glActiveTexture(GL_TEXTURE2);
      glBindTexture(GL_TEXTURE_2D_ARRAY, ceiling_tex);
      glActiveTexture(GL_TEXTURE0);

      const GLint l_cfo = loc("camera_from_object"), l_wfo = loc("world_from_object");
      const GLint l_id = loc("instance_id"), l_color = loc("base_color");
      const GLint l_rough = loc("roughness"), l_metal = loc("metallic"), l_spec = loc("specular");
      const GLint l_uvo = loc("uv_origin"), l_uvs = loc("uv_size");
      const auto set_pose = [&](const Pose& world_from_object) {
        const Eigen::Matrix4f cfo = (camera_from_world * world_from_object).matrix().cast<float>();
        const Eigen::Matrix4f wfo = world_from_object.matrix().cast<float>();
        glUniformMatrix4fv(l_cfo, 1, GL_FALSE, cfo.data());
        glUniformMatrix4fv(l_wfo, 1, GL_FALSE, wfo.data());
      };
      const auto set_material = [&](const SurfaceMaterial& m) {
        glUniform3fv(l_color, 1, m.color_a.data());
        glUniform1f(l_rough, m.roughness_a);
        glUniform1f(l_metal, m.metallic);
        glUniform1f(l_spec, m.specular);
      };
      if (look_key == -2) {
        set_pose(Pose::Identity());
        set_material(scene.room_material);
        glUniform1ui(l_id, 0);
        for (std::size_t p = 0; p < room_parts.size(); ++p) {
          glBindTexture(GL_TEXTURE_2D, room_textures[p]);
          glUniform2fv(l_uvo, 1, room_geometry[p].uv_origin.data());
          glUniform2fv(l_uvs, 1, room_geometry[p].uv_size.data());
          glBindVertexArray(room_parts[p].vao);
          glDrawElements(GL_TRIANGLES, room_parts[p].count, GL_UNSIGNED_INT, nullptr);
        }
        return;
      }
      for (std::size_t i = 0; i < scene.instances.size(); ++i) {
        if (only_instance >= 0 && static_cast<int>(i) != only_instance) continue;
        const auto& inst = scene.instances[i];
        if ((inst.material.look != nullptr) != looks) continue;
        set_pose(inst.world_from_object);
        glUniform1ui(l_id, static_cast<unsigned>(i + 1));
        const GpuMesh& m = meshes[static_cast<std::size_t>(inst.mesh)];
        glBindVertexArray(m.vao);
        if (!looks) {
          // Objects: the material's first colour and roughness (their patterns are constant).
          set_material(inst.material);
          glDrawElements(GL_TRIANGLES, m.count, GL_UNSIGNED_INT, nullptr);
          continue;
        }
        const LookJitter& j = inst.material.jitter;
        glUniform4f(loc("jitter"), j.hue_shift, j.saturation_scale, j.value_scale,
                    j.roughness_scale);
        glUniform1f(loc("metallic_offset"), j.metallic_offset);
        glUniform1f(l_spec, inst.material.specular);
        for (const GpuMesh::Part& part : m.parts) {
          const PartMaterial& pm = PartOf(*inst.material.look, part);
          if (static_cast<int>(LookKey(pm)) == look_key) DrawPart(prog, pm, part);
        }
      }
    };
    if (scene.room && only_instance < 0) draw_with(-2);
    draw_with(-1);
    std::set<unsigned> look_keys;
    for (std::size_t i = 0; i < scene.instances.size(); ++i) {
      const auto& inst = scene.instances[i];
      if (!inst.material.look || (only_instance >= 0 && static_cast<int>(i) != only_instance))
        continue;
      for (const GpuMesh::Part& part : meshes[static_cast<std::size_t>(inst.mesh)].parts)
        look_keys.insert(LookKey(PartOf(*inst.material.look, part)));
    }
    for (const unsigned key : look_keys) {
      if (key & kAlphaBit) CutOutTests();  // the alpha-tested keys come last
      draw_with(static_cast<int>(key));
    }
    glDisable(GL_STENCIL_TEST);
    glActiveTexture(GL_TEXTURE0);
    glFinish();
  }

  // The depth pre-pass of a frame: the room and every opaque part (a cut-out's holes are
  // found by the shading programs' test), colour writes off. Leaves the tests of the opaque
  // shading passes that follow set: depth GL_LEQUAL, and a stencil that lets only the first
  // fragment drawn at a pixel's nearest depth shade it, the one GL_LESS alone would keep (the
  // same ids and colours as without the pre-pass). Cut-outs then draw with CutOutTests.
  void DrawDepth(const Eigen::Matrix4f& clip_from_camera, const Pose& camera_from_world) {
    const GLuint p = depth_program;
    glUseProgram(p);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    glUniformMatrix4fv(Loc(p, "clip_from_camera"), 1, GL_FALSE, clip_from_camera.data());
    const GLint l_cfo = Loc(p, "camera_from_object");
    const auto set_pose = [&](const Pose& world_from_object) {
      const Eigen::Matrix4f cfo = (camera_from_world * world_from_object).matrix().cast<float>();
      glUniformMatrix4fv(l_cfo, 1, GL_FALSE, cfo.data());
    };
    if (scene.room) {
      set_pose(Pose::Identity());
      for (const GpuMesh& part : room_parts) {
        glBindVertexArray(part.vao);
        glDrawElements(GL_TRIANGLES, part.count, GL_UNSIGNED_INT, nullptr);
      }
    }
    for (const auto& inst : scene.instances) {
      set_pose(inst.world_from_object);
      const GpuMesh& m = meshes[static_cast<std::size_t>(inst.mesh)];
      glBindVertexArray(m.vao);
      if (!inst.material.look || !HasCutOut(*inst.material.look)) {
        glDrawElements(GL_TRIANGLES, m.count, GL_UNSIGNED_INT, nullptr);
        continue;
      }
      for (const GpuMesh::Part& part : m.parts) {
        if (PartOf(*inst.material.look, part).alpha_cutoff >= 0) continue;
        DrawPartTriangles(part);
      }
    }
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthFunc(GL_LEQUAL);
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_EQUAL, 0, 0xFF);
    glStencilOp(GL_KEEP, GL_KEEP, GL_INCR);
  }

  // The tests for cut-out parts after a pre-pass (which left them out): in front of the
  // nearest opaque surface only, and each over the last, as GL_LESS alone.
  static void CutOutTests() {
    glDisable(GL_STENCIL_TEST);
    glDepthFunc(GL_LESS);
  }

  static const PartMaterial& PartOf(const ObjectLook& look, const GpuMesh::Part& part) {
    return look.parts[part.material < look.parts.size() ? part.material : 0];
  }

  // The maps of a material in the order of the LOOK shader's LOOK_MAPS bits, and their
  // samplers' names.
  static std::array<const Texture*, 7> LookMaps(const PartMaterial& pm) {
    return {pm.base_color_map, pm.metallic_roughness_map, pm.metallic_map, pm.roughness_map,
            pm.normal_map,     pm.emissive_map,           pm.opacity_map};
  }
  static constexpr const char* kLookMapNames[7] = {
      "base_color_map", "metallic_roughness_map", "metallic_map", "roughness_map",
      "normal_map",     "emissive_map",           "opacity_map"};

  // Which LOOK program draws a material: bit k for map k of LookMaps, kAlphaBit for an alpha
  // test.
  static constexpr unsigned kAlphaBit = 1u << 7;
  static unsigned LookKey(const PartMaterial& pm) {
    unsigned key = pm.alpha_cutoff >= 0 ? kAlphaBit : 0u;
    const auto maps = LookMaps(pm);
    for (unsigned k = 0; k < maps.size(); ++k)
      if (maps[k]) key |= 1u << k;
    return key;
  }

  // A shading program's variant: bits 0-7 a LookKey, then what the bits below name.
  static constexpr unsigned kLookBit = 1u << 8;      // a mesh file's look (LOOK)
  static constexpr unsigned kRoomBit = 1u << 9;      // the room's texture (ROOM_TEXTURE)
  static constexpr unsigned kPointBit = 1u << 10;    // the point light's shadows
  static constexpr unsigned kCeilingBit = 1u << 11;  // the ceiling's shadows

  GLuint Program(unsigned key) {
    auto it = programs.find(key);
    if (it == programs.end()) {
      std::string defines = fmt::format(
          "#define ROOM_TEXTURE {}\n#define POINT_SHADOWS {}\n#define CEILING_SHADOWS {}\n",
          key & kRoomBit ? 1 : 0, key & kPointBit ? 1 : 0, key & kCeilingBit ? 1 : 0);
      if (key & kLookBit)
        defines += fmt::format("#define LOOK 1\n#define LOOK_MAPS {}\n#define LOOK_ALPHA {}\n",
                               key & (kAlphaBit - 1), key & kAlphaBit ? 1 : 0);
      it = programs.emplace(key, Link(kVertexShader, kFragmentShader, defines)).first;
    }
    return it->second;
  }

  // One material's triangles of an instance drawn with its file's look (EvaluatePart's
  // factors and maps) by `prog`, the LOOK program of its LookKey.
  void DrawPart(GLuint prog, const PartMaterial& pm, const GpuMesh::Part& part) {
    glUniform3fv(Loc(prog, "base_color"), 1, pm.base_color.data());
    glUniform1f(Loc(prog, "roughness"), pm.roughness);
    glUniform1f(Loc(prog, "metallic"), pm.metallic);
    glUniform3fv(Loc(prog, "emissive"), 1, pm.emissive.data());
    glUniform1f(Loc(prog, "alpha_cutoff"), pm.alpha_cutoff);
    glUniform1f(Loc(prog, "opacity"), pm.opacity);
    glUniform1i(Loc(prog, "opacity_alpha"),
                pm.opacity_map && pm.opacity_map->channels() == 4 ? 1 : 0);
    const auto maps = LookMaps(pm);
    for (int k = 0; k < 7; ++k) {
      if (!maps[static_cast<std::size_t>(k)]) continue;
      glUniform1i(Loc(prog, kLookMapNames[k]), kLookUnit + k);
      glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + kLookUnit + k));
      glBindTexture(GL_TEXTURE_2D, TextureOf(*maps[static_cast<std::size_t>(k)]));
    }
    DrawPartTriangles(part);
  }

  // One material's triangles of the bound mesh.
  static void DrawPartTriangles(const GpuMesh::Part& part) {
    glDrawElements(
        GL_TRIANGLES, part.count, GL_UNSIGNED_INT,
        reinterpret_cast<void*>(static_cast<std::size_t>(part.first) * sizeof(unsigned)));
  }

  template <typename T>
  void Read(int attachment, GLenum format, GLenum type, int channels, Image<T>& out) {
    if (out.width() != fb_width || out.height() != fb_height || out.channels() != channels)
      out = Image<T>(fb_width, fb_height, channels);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
    glReadBuffer(static_cast<GLenum>(GL_COLOR_ATTACHMENT0 + attachment));
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    // Rows come bottom-up in GL and top-down in the image; the projection already put image
    // row v at GL row v, so the buffers have the same order.
    glReadPixels(0, 0, fb_width, fb_height, format, type, &out.at(0, 0, 0));
  }
};

Rasterizer::Rasterizer(const std::vector<const Mesh*>& meshes, const RasterSettings& settings)
    : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.settings = settings;
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display)
    im.display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (im.display == EGL_NO_DISPLAY) im.display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  EGLint major = 0, minor = 0;
  if (im.display == EGL_NO_DISPLAY || !eglInitialize(im.display, &major, &minor))
    throw Error("rasterizer: no EGL display (install libegl-mesa0 and libgl1-mesa-dri)");
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config;
  EGLint n_configs = 0;
  if (!eglChooseConfig(im.display, config_attribs, &config, 1, &n_configs) || n_configs < 1)
    throw Error("rasterizer: no EGL config for desktop OpenGL");
  if (!eglBindAPI(EGL_OPENGL_API)) throw Error("rasterizer: eglBindAPI(EGL_OPENGL_API) failed");
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                4,
                                EGL_CONTEXT_MINOR_VERSION,
                                5,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
  im.context = eglCreateContext(im.display, config, EGL_NO_CONTEXT, ctx_attribs);
  if (im.context == EGL_NO_CONTEXT)
    throw Error("rasterizer: cannot create an OpenGL 4.5 core context");
  im.MakeCurrent();
  im.name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  im.Program(Impl::kRoomBit | Impl::kPointBit | Impl::kCeilingBit);  // a shader error shows here
  im.depth_program = Link(kVertexShader, kDepthFragmentShader);
  im.shadow_program = Link(kShadowVertexShader, kShadowFragmentShader);
  im.shadow_alpha_program = Link(kShadowVertexShader, kShadowFragmentShader, "#define ALPHA 1\n");
  for (const Mesh* m : meshes) im.meshes.push_back(im.UploadMesh(*m));
  im.CreateShadowTargets();
  glEnable(GL_TEXTURE_CUBE_MAP_SEAMLESS);
  glGenTextures(1, &im.white_texture);
  glBindTexture(GL_TEXTURE_2D, im.white_texture);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA16F, 1, 1);
  const float white[4] = {1, 1, 1, 1};
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, 1, 1, GL_RGBA, GL_FLOAT, white);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
}

Rasterizer::~Rasterizer() {
  if (impl_->display != EGL_NO_DISPLAY) {
    eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (impl_->context != EGL_NO_CONTEXT) eglDestroyContext(impl_->display, impl_->context);
    eglTerminate(impl_->display);
  }
}

const std::string& Rasterizer::renderer_name() const { return impl_->name; }

void Rasterizer::SetScene(const RenderScene& scene) {
  Impl& im = *impl_;
  for (const auto& inst : scene.instances)
    if (inst.mesh < 0 || inst.mesh >= static_cast<int>(im.meshes.size()))
      throw Error(fmt::format("rasterizer: mesh index {} out of range ({} meshes)", inst.mesh,
                              im.meshes.size()));
  im.MakeCurrent();
  if (scene.room) {
    const float h = scene.room_half_extent_m, z = scene.room_wall_height_m;
    if (h != im.baked_h || z != im.baked_z) {
      for (auto& p : im.room_parts) {
        glDeleteVertexArrays(1, &p.vao);
        glDeleteBuffers(1, &p.vbo);
        glDeleteBuffers(1, &p.ibo);
      }
      im.room_parts.clear();
      im.room_geometry = RoomParts(h, z);
      for (const auto& part : im.room_geometry) im.room_parts.push_back(im.UploadRoomPart(part));
    }
    if (im.room_textures.empty() || h != im.baked_h || z != im.baked_z ||
        !SameMaterial(scene.room_material, im.baked_material)) {
      if (!im.room_textures.empty())
        glDeleteTextures(static_cast<GLsizei>(im.room_textures.size()), im.room_textures.data());
      im.room_textures.clear();
      for (std::size_t p = 0; p < im.room_geometry.size(); ++p) {
        const int size = p == 0 ? im.settings.room_texture_size : im.settings.room_texture_size / 2;
        im.room_textures.push_back(
            im.BakeRoomTexture(scene.room_material, im.room_geometry[p], std::max(1, size)));
      }
      im.baked_material = scene.room_material;
    }
    im.baked_h = h;
    im.baked_z = z;
  }
  im.scene = scene;
  im.has_scene = true;
}

void Rasterizer::SetInstancePoses(const std::vector<Pose>& world_from_object) {
  Impl& im = *impl_;
  if (world_from_object.size() != im.scene.instances.size())
    throw Error(fmt::format("rasterizer: {} poses for {} instances", world_from_object.size(),
                            im.scene.instances.size()));
  for (std::size_t i = 0; i < world_from_object.size(); ++i)
    im.scene.instances[i].world_from_object = world_from_object[i];
}

RenderResult Rasterizer::Render(const CameraIntrinsics& camera, const Pose& world_from_camera) {
  Impl& im = *impl_;
  im.Draw(camera, world_from_camera, -1);
  RenderResult r;
  Image<float>& rgba = im.read_rgba;
  im.Read(0, GL_RGBA, GL_FLOAT, 4, rgba);
  r.color = Image<float>(camera.width, camera.height, 3);
  r.specular = Image<float>(camera.width, camera.height, 1);
  const std::size_t n = static_cast<std::size_t>(camera.width) * camera.height;
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) r.color.data()[i * 3 + c] = rgba.data()[i * 4 + c];
    r.specular.data()[i] = rgba.data()[i * 4 + 3];
  }
  Image<std::uint32_t>& ids = im.read_ids;
  im.Read(1, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, ids);
  r.instance = Image<std::uint16_t>(camera.width, camera.height, 1);
  for (std::size_t i = 0; i < n; ++i)
    r.instance.data()[i] = static_cast<std::uint16_t>(ids.data()[i]);
  im.Read(2, GL_RED, GL_FLOAT, 1, r.depth);
  if (im.settings.normals) {
    im.Read(3, GL_RGB, GL_FLOAT, 3, r.normal);
    im.Read(4, GL_RGB, GL_FLOAT, 3, r.albedo);
  }
  return r;
}

int MaskPixelCount(const Image<std::uint8_t>& mask) {
  return static_cast<int>(
      std::count_if(mask.data(), mask.data() + mask.size(), [](std::uint8_t v) { return v != 0; }));
}

int Rasterizer::AmodalPixelCount(int instance, const CameraIntrinsics& camera,
                                 const Pose& world_from_camera) {
  Impl& im = *impl_;
  const RenderInstance& inst = im.Instance(instance);
  if (inst.material.look && Impl::HasCutOut(*inst.material.look))
    return MaskPixelCount(RenderAmodalMask(instance, camera, world_from_camera));
  im.MakeCurrent();
  im.EnsureFramebuffer(camera.width, camera.height);
  glBindFramebuffer(GL_FRAMEBUFFER, im.fbo);
  glViewport(0, 0, camera.width, camera.height);
  glClearStencil(0);
  glClear(GL_STENCIL_BUFFER_BIT);
  // Every fragment of the instance, each pixel counted once: the stencil lets the first
  // through, and the query counts what passes.
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_EQUAL, 0, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_INCR);
  glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  const GLuint p = im.depth_program;
  glUseProgram(p);
  const Eigen::Matrix4f clip_from_camera = im.ClipFromCamera(camera);
  glUniformMatrix4fv(im.Loc(p, "clip_from_camera"), 1, GL_FALSE, clip_from_camera.data());
  const Eigen::Matrix4f cfo =
      (world_from_camera.inverse() * inst.world_from_object).matrix().cast<float>();
  glUniformMatrix4fv(im.Loc(p, "camera_from_object"), 1, GL_FALSE, cfo.data());
  GLuint query = 0;
  glGenQueries(1, &query);
  glBeginQuery(GL_SAMPLES_PASSED, query);
  const auto& m = im.meshes[static_cast<std::size_t>(inst.mesh)];
  glBindVertexArray(m.vao);
  glDrawElements(GL_TRIANGLES, m.count, GL_UNSIGNED_INT, nullptr);
  glEndQuery(GL_SAMPLES_PASSED);
  GLuint samples = 0;
  glGetQueryObjectuiv(query, GL_QUERY_RESULT, &samples);
  glDeleteQueries(1, &query);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDisable(GL_STENCIL_TEST);
  glEnable(GL_DEPTH_TEST);
  return static_cast<int>(samples);
}

Image<std::uint8_t> Rasterizer::RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                                 const Pose& world_from_camera) {
  Impl& im = *impl_;
  im.Instance(instance);  // checked
  im.Draw(camera, world_from_camera, instance);
  Image<std::uint32_t>& ids = im.read_ids;
  im.Read(1, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, ids);
  Image<std::uint8_t> mask(camera.width, camera.height, 1);
  for (std::size_t i = 0; i < mask.size(); ++i) mask.data()[i] = ids.data()[i] ? 255 : 0;
  return mask;
}

}  // namespace cad2skill::render
