#include "render/rasterizer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <array>
#include <cstring>
#include <string>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill::render {
namespace {

const char* kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 camera_from_object;
uniform mat4 clip_from_camera;
uniform mat4 world_from_object;
out vec3 world_position;
out vec3 world_normal;
out float camera_z;
void main() {
  vec4 c = camera_from_object * vec4(position, 1.0);
  camera_z = c.z;
  world_position = (world_from_object * vec4(position, 1.0)).xyz;
  world_normal = mat3(world_from_object) * normal;
  gl_Position = clip_from_camera * c;
}
)";

const char* kFragmentShader = R"(#version 450 core
in vec3 world_position;
in vec3 world_normal;
in float camera_z;
uniform uint instance_id;
uniform vec3 base_color;
uniform vec3 camera_position;
uniform vec3 point_position;
uniform vec3 point_intensity;
uniform int point_on;
uniform vec3 ceiling_radiance;
uniform float ceiling_height;
uniform float ceiling_area;
uniform int ceiling_on;
layout(location = 0) out vec4 color;
layout(location = 1) out uint id;
layout(location = 2) out float depth;
void main() {
  vec3 n = normalize(world_normal);
  if (dot(n, camera_position - world_position) < 0.0) n = -n;  // two-sided
  vec3 radiance = vec3(0.0);
  vec3 albedo_over_pi = base_color / 3.14159265;
  if (point_on != 0) {
    vec3 l = point_position - world_position;
    float d2 = max(dot(l, l), 1e-6);
    radiance += albedo_over_pi * point_intensity * max(dot(n, l * inversesqrt(d2)), 0.0) / d2;
  }
  if (ceiling_on != 0) {
    // The ceiling as one small area light at its centre (cosines at both ends).
    vec3 l = vec3(0.0, 0.0, ceiling_height) - world_position;
    float d2 = max(dot(l, l), 1e-6);
    vec3 dir = l * inversesqrt(d2);
    radiance += albedo_over_pi * ceiling_radiance * ceiling_area * max(dot(n, dir), 0.0) *
                max(dir.z, 0.0) / d2;
  }
  color = vec4(radiance, 1.0);
  id = instance_id;
  depth = camera_z;
}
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

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei count = 0;
};

}  // namespace

struct Rasterizer::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  GLuint program = 0;
  std::vector<GpuMesh> meshes;  // the scene's meshes, then the room
  GpuMesh room;
  RenderScene scene;
  bool has_scene = false;
  std::string name;
  int fb_width = 0, fb_height = 0;
  GLuint fbo = 0, color_tex = 0, id_tex = 0, depth_tex = 0, depth_rb = 0;

  void MakeCurrent() const {
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw Error("rasterizer: eglMakeCurrent failed");
  }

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
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<void*>(3 * sizeof(float)));
    glBindVertexArray(0);
    m.count = static_cast<GLsizei>(indices.size());
    return m;
  }

  // Flat-shaded copy (face normals), so the colour matches the path tracer's geometric normals.
  GpuMesh UploadMesh(const Mesh& mesh) {
    std::vector<float> v;
    std::vector<unsigned> idx;
    v.reserve(mesh.triangles.size() * 18);
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3f a = mesh.positions[static_cast<std::size_t>(t[0])];
      const Eigen::Vector3f b = mesh.positions[static_cast<std::size_t>(t[1])];
      const Eigen::Vector3f c = mesh.positions[static_cast<std::size_t>(t[2])];
      Eigen::Vector3f n = (b - a).cross(c - a);
      if (n.squaredNorm() > 0) n.normalize();
      for (const auto* p : {&a, &b, &c}) {
        v.insert(v.end(), {p->x(), p->y(), p->z(), n.x(), n.y(), n.z()});
        idx.push_back(static_cast<unsigned>(idx.size()));
      }
    }
    return Upload(v, idx);
  }

  void EnsureFramebuffer(int w, int h) {
    if (w == fb_width && h == fb_height && fbo) return;
    if (fbo) {
      glDeleteFramebuffers(1, &fbo);
      glDeleteTextures(1, &color_tex);
      glDeleteTextures(1, &id_tex);
      glDeleteTextures(1, &depth_tex);
      glDeleteRenderbuffers(1, &depth_rb);
    }
    const auto tex = [&](GLenum internal) {
      GLuint t = 0;
      glGenTextures(1, &t);
      glBindTexture(GL_TEXTURE_2D, t);
      glTexStorage2D(GL_TEXTURE_2D, 1, internal, w, h);
      return t;
    };
    color_tex = tex(GL_RGBA32F);
    id_tex = tex(GL_R32UI);
    depth_tex = tex(GL_R32F);
    glGenRenderbuffers(1, &depth_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_tex, 0);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, id_tex, 0);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT2, GL_TEXTURE_2D, depth_tex, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
    const GLenum bufs[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glDrawBuffers(3, bufs);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw Error(fmt::format("rasterizer: framebuffer {}x{} is incomplete", w, h));
    fb_width = w;
    fb_height = h;
  }

  // Draws the scene (or one instance) into the framebuffer.
  void Draw(const CameraIntrinsics& cam, const Pose& world_from_camera, int only_instance) {
    if (!has_scene) throw Error("rasterizer: no scene set");
    MakeCurrent();
    EnsureFramebuffer(cam.width, cam.height);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, cam.width, cam.height);
    const float zero[4] = {0, 0, 0, 0};
    const GLuint zero_id[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
    glClearBufferuiv(GL_COLOR, 1, zero_id);
    glClearBufferfv(GL_COLOR, 2, zero);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glUseProgram(program);
    // OpenCV pinhole to clip space: pixel centre (u, v) lands at window (u + 0.5, v + 0.5), so
    // GL's bottom-up rows read back as image rows top-down with no flip.
    const double n = 0.01, f = 100.0, W = cam.width, H = cam.height;
    Eigen::Matrix4f P = Eigen::Matrix4f::Zero();
    P(0, 0) = static_cast<float>(2 * cam.fx / W);
    P(0, 2) = static_cast<float>(2 * (cam.cx + 0.5) / W - 1);
    P(1, 1) = static_cast<float>(2 * cam.fy / H);
    P(1, 2) = static_cast<float>(2 * (cam.cy + 0.5) / H - 1);
    P(2, 2) = static_cast<float>((f + n) / (f - n));
    P(2, 3) = static_cast<float>(-2 * f * n / (f - n));
    P(3, 2) = 1;
    const auto loc = [&](const char* name) { return glGetUniformLocation(program, name); };
    glUniformMatrix4fv(loc("clip_from_camera"), 1, GL_FALSE, P.data());
    const Eigen::Vector3f cam_pos = world_from_camera.translation().cast<float>();
    glUniform3fv(loc("camera_position"), 1, cam_pos.data());
    const Lights& L = scene.lights;
    glUniform3fv(loc("point_position"), 1, L.point_position.data());
    glUniform3fv(loc("point_intensity"), 1, L.point_intensity.data());
    glUniform1i(loc("point_on"), scene.point_light ? 1 : 0);
    glUniform3fv(loc("ceiling_radiance"), 1, L.ceiling_radiance.data());
    glUniform1f(loc("ceiling_height"), L.ceiling_height_m);
    glUniform1f(loc("ceiling_area"), 4 * L.ceiling_half_extent_m * L.ceiling_half_extent_m);
    glUniform1i(loc("ceiling_on"), scene.ceiling_light ? 1 : 0);
    const Pose camera_from_world = world_from_camera.inverse();
    const auto draw = [&](const GpuMesh& m, const Pose& world_from_object, unsigned id,
                          const Eigen::Vector3f& color) {
      const Eigen::Matrix4f cfo = (camera_from_world * world_from_object).matrix().cast<float>();
      const Eigen::Matrix4f wfo = world_from_object.matrix().cast<float>();
      glUniformMatrix4fv(loc("camera_from_object"), 1, GL_FALSE, cfo.data());
      glUniformMatrix4fv(loc("world_from_object"), 1, GL_FALSE, wfo.data());
      glUniform1ui(loc("instance_id"), id);
      glUniform3fv(loc("base_color"), 1, color.data());
      glBindVertexArray(m.vao);
      glDrawElements(GL_TRIANGLES, m.count, GL_UNSIGNED_INT, nullptr);
    };
    if (scene.room && only_instance < 0)
      draw(room, Pose::Identity(), 0, scene.room_material.color_a);
    for (std::size_t i = 0; i < scene.instances.size(); ++i) {
      if (only_instance >= 0 && static_cast<int>(i) != only_instance) continue;
      const auto& inst = scene.instances[i];
      draw(meshes[static_cast<std::size_t>(inst.mesh)], inst.world_from_object,
           static_cast<unsigned>(i + 1), inst.material.color_a);
    }
    glFinish();
  }

  template <typename T>
  void Read(int attachment, GLenum format, GLenum type, int channels, Image<T>& out) {
    std::vector<T> buf(static_cast<std::size_t>(fb_width) * fb_height * channels);
    glReadBuffer(static_cast<GLenum>(GL_COLOR_ATTACHMENT0 + attachment));
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, fb_width, fb_height, format, type, buf.data());
    out = Image<T>(fb_width, fb_height, channels);
    for (int y = 0; y < fb_height; ++y) {
      const T* src = buf.data() + static_cast<std::size_t>(y) * fb_width * channels;
      std::memcpy(&out.at(0, y, 0), src, sizeof(T) * static_cast<std::size_t>(fb_width) * channels);
    }
  }
};

Rasterizer::Rasterizer(const std::vector<const Mesh*>& meshes) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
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
  const GLuint vs = Compile(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fs = Compile(GL_FRAGMENT_SHADER, kFragmentShader);
  im.program = glCreateProgram();
  glAttachShader(im.program, vs);
  glAttachShader(im.program, fs);
  glLinkProgram(im.program);
  GLint ok = 0;
  glGetProgramiv(im.program, GL_LINK_STATUS, &ok);
  if (!ok) throw Error("rasterizer: shader program does not link");
  glDeleteShader(vs);
  glDeleteShader(fs);
  for (const Mesh* m : meshes) im.meshes.push_back(im.UploadMesh(*m));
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
    // Floor and four walls, as the path tracer builds them.
    Mesh room;
    const float h = scene.room_half_extent_m, z = scene.room_wall_height_m;
    const auto quad = [&](Eigen::Vector3f a, Eigen::Vector3f b, Eigen::Vector3f c,
                          Eigen::Vector3f d) {
      const int k = static_cast<int>(room.positions.size());
      room.positions.insert(room.positions.end(), {a, b, c, d});
      room.triangles.push_back({k, k + 1, k + 2});
      room.triangles.push_back({k, k + 2, k + 3});
    };
    quad({-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0});
    quad({h, -h, 0}, {h, h, 0}, {h, h, z}, {h, -h, z});
    quad({-h, -h, 0}, {-h, h, 0}, {-h, h, z}, {-h, -h, z});
    quad({-h, h, 0}, {h, h, 0}, {h, h, z}, {-h, h, z});
    quad({-h, -h, 0}, {h, -h, 0}, {h, -h, z}, {-h, -h, z});
    im.room = im.UploadMesh(room);
  }
  im.scene = scene;
  im.has_scene = true;
}

RenderResult Rasterizer::Render(const CameraIntrinsics& camera, const Pose& world_from_camera) {
  Impl& im = *impl_;
  im.Draw(camera, world_from_camera, -1);
  RenderResult r;
  Image<float> rgba;
  im.Read(0, GL_RGBA, GL_FLOAT, 4, rgba);
  r.color = Image<float>(camera.width, camera.height, 3);
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      for (int c = 0; c < 3; ++c) r.color.at(x, y, c) = rgba.at(x, y, c);
  Image<std::uint32_t> ids;
  im.Read(1, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, ids);
  r.instance = Image<std::uint16_t>(camera.width, camera.height, 1);
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      r.instance.at(x, y, 0) = static_cast<std::uint16_t>(ids.at(x, y, 0));
  im.Read(2, GL_RED, GL_FLOAT, 1, r.depth);
  return r;
}

Image<std::uint8_t> Rasterizer::RenderAmodalMask(int instance, const CameraIntrinsics& camera,
                                                 const Pose& world_from_camera) {
  Impl& im = *impl_;
  if (instance < 0 || instance >= static_cast<int>(im.scene.instances.size()))
    throw Error(fmt::format("rasterizer: instance {} out of range", instance));
  im.Draw(camera, world_from_camera, instance);
  Image<std::uint32_t> ids;
  im.Read(1, GL_RED_INTEGER, GL_UNSIGNED_INT, 1, ids);
  Image<std::uint8_t> mask(camera.width, camera.height, 1);
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) mask.at(x, y, 0) = ids.at(x, y, 0) ? 255 : 0;
  return mask;
}

}  // namespace cad2skill::render
