// Textured test parts written from code: a mesh with UVs as OBJ + MTL + PNG files, or as one
// binary glTF (GLB) with its PNG textures embedded and glTF's PBR factors. Header-only, for tests
// and for tests/tools/make_textured_part.cc.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/mesh.h"

namespace cad2skill::testing {

// A quad of side `size_m` in the z = 0 plane centred on the origin, normal +z, UVs (0, 0) at
// (-s/2, -s/2) to (1, 1) at (s/2, s/2).
inline Mesh TexturedQuad(float size_m) {
  const float h = size_m / 2;
  Mesh m;
  m.positions = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  m.normals.assign(4, Eigen::Vector3f(0, 0, 1));
  m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.triangle_materials = {0, 0};
  return m;
}

// A box of size x, y, z (metres) centred on the origin; each face's UVs span the whole texture,
// u along the face's first edge and v along its second, seen from outside.
inline Mesh TexturedBox(const Eigen::Vector3f& size) {
  Mesh m;
  const Eigen::Vector3f h = size / 2;
  // Each face: its normal's axis and sign; u and v axes such that u x v is the outward normal.
  for (int f = 0; f < 6; ++f) {
    const int n = f / 2, sign = f % 2 ? -1 : 1;
    int ua = (n + 1) % 3, va = (n + 2) % 3;
    if (sign < 0) std::swap(ua, va);
    const int base = static_cast<int>(m.positions.size());
    const float corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const auto& c : corners) {
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      p[n] = static_cast<float>(sign) * h[n];
      p[ua] = c[0] * h[ua];
      p[va] = c[1] * h[va];
      m.positions.push_back(p);
      Eigen::Vector3f normal = Eigen::Vector3f::Zero();
      normal[n] = static_cast<float>(sign);
      m.normals.push_back(normal);
      m.uvs.emplace_back((c[0] + 1) / 2, (c[1] + 1) / 2);
    }
    m.triangles.emplace_back(base, base + 1, base + 2);
    m.triangles.emplace_back(base, base + 2, base + 3);
  }
  m.triangle_materials.assign(m.triangles.size(), 0);
  return m;
}

// A label-like texture of size x size pixels (sRGB bytes, BGR as OpenCV writes them): a checker
// of `cells` x `cells` in two colours with a red band across the top rows, so that a flip in
// either direction shows.
inline cv::Mat LabelTexture(int size, int cells) {
  cv::Mat img(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const int cx = x * cells / size, cy = y * cells / size;
      const bool light = (cx + cy) % 2 == 0;
      cv::Vec3b c = light ? cv::Vec3b(230, 230, 230) : cv::Vec3b(150, 60, 20);  // BGR
      if (y < size / 8) c = cv::Vec3b(20, 20, 210);
      img.at<cv::Vec3b>(y, x) = c;
    }
  }
  return img;
}

// Writes `name`.obj, `name`.mtl and `name`_color.png in `folder` (positions in millimetres): one
// material `label` with the texture as map_Kd.
inline void WriteTexturedObj(const std::filesystem::path& folder, const std::string& name,
                             const Mesh& mesh, const cv::Mat& texture) {
  std::filesystem::create_directories(folder);
  cv::imwrite((folder / (name + "_color.png")).string(), texture);
  std::ofstream mtl(folder / (name + ".mtl"));
  mtl << "newmtl label\nKd 1 1 1\nNs 50\nmap_Kd " << name << "_color.png\n";
  std::ofstream obj(folder / (name + ".obj"));
  obj << "mtllib " << name << ".mtl\n";
  for (const auto& p : mesh.positions)
    obj << "v " << p.x() * 1000 << ' ' << p.y() * 1000 << ' ' << p.z() * 1000 << '\n';
  for (const auto& t : mesh.uvs) obj << "vt " << t.x() << ' ' << t.y() << '\n';
  for (const auto& n : mesh.normals) obj << "vn " << n.x() << ' ' << n.y() << ' ' << n.z() << '\n';
  obj << "usemtl label\n";
  for (const auto& t : mesh.triangles) {
    obj << 'f';
    for (int k = 0; k < 3; ++k) obj << ' ' << t[k] + 1 << '/' << t[k] + 1 << '/' << t[k] + 1;
    obj << '\n';
  }
}

struct GlbMaterial {
  std::array<double, 4> base_color{1, 1, 1, 1};
  double metallic = 0, roughness = 0.5;
  std::optional<cv::Mat> base_color_texture;  // sRGB, BGR
  std::optional<cv::Mat> normal_texture;      // tangent space, BGR of (n + 1) / 2
  std::string alpha_mode;                     // glTF's alphaMode; empty: not written (OPAQUE)
  double alpha_cutoff = 0.5;
};

// Writes a binary glTF (positions in metres) with one material, textures embedded as PNG.
inline void WriteGlb(const std::filesystem::path& file, const Mesh& mesh, const GlbMaterial& mat) {
  std::vector<std::uint8_t> bin;
  nlohmann::json views = nlohmann::json::array(), accessors = nlohmann::json::array();
  const auto add_view = [&](const void* data, std::size_t bytes, int target) {
    while (bin.size() % 4) bin.push_back(0);
    nlohmann::json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    const auto* b = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), b, b + bytes);
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  };
  std::vector<float> pos, nrm, uv;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const auto& p = mesh.positions[i];
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    pos.insert(pos.end(), {p.x(), p.y(), p.z()});
    const auto& n = mesh.normals[i];
    nrm.insert(nrm.end(), {n.x(), n.y(), n.z()});
    // glTF's UV origin is the image's top-left: v flipped (assimp flips it back).
    uv.insert(uv.end(), {mesh.uvs[i].x(), 1.f - mesh.uvs[i].y()});
  }
  std::vector<std::uint32_t> idx;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) idx.push_back(static_cast<std::uint32_t>(t[k]));
  const auto count = mesh.positions.size();
  accessors.push_back({{"bufferView", add_view(pos.data(), pos.size() * 4, 34962)},
                       {"componentType", 5126},
                       {"count", count},
                       {"type", "VEC3"},
                       {"min", {lo.x(), lo.y(), lo.z()}},
                       {"max", {hi.x(), hi.y(), hi.z()}}});
  accessors.push_back({{"bufferView", add_view(nrm.data(), nrm.size() * 4, 34962)},
                       {"componentType", 5126},
                       {"count", count},
                       {"type", "VEC3"}});
  accessors.push_back({{"bufferView", add_view(uv.data(), uv.size() * 4, 34962)},
                       {"componentType", 5126},
                       {"count", count},
                       {"type", "VEC2"}});
  accessors.push_back({{"bufferView", add_view(idx.data(), idx.size() * 4, 34963)},
                       {"componentType", 5125},
                       {"count", idx.size()},
                       {"type", "SCALAR"}});
  nlohmann::json images = nlohmann::json::array(), textures = nlohmann::json::array();
  const auto add_texture = [&](const cv::Mat& img) {
    std::vector<std::uint8_t> png;
    cv::imencode(".png", img, png);
    images.push_back(
        {{"bufferView", add_view(png.data(), png.size(), 0)}, {"mimeType", "image/png"}});
    textures.push_back({{"source", images.size() - 1}, {"sampler", 0}});
    return static_cast<int>(textures.size()) - 1;
  };
  nlohmann::json pbr = {{"baseColorFactor", mat.base_color},
                        {"metallicFactor", mat.metallic},
                        {"roughnessFactor", mat.roughness}};
  if (mat.base_color_texture)
    pbr["baseColorTexture"] = {{"index", add_texture(*mat.base_color_texture)}};
  nlohmann::json material = {{"name", "part"}, {"pbrMetallicRoughness", pbr}};
  if (!mat.alpha_mode.empty()) {
    material["alphaMode"] = mat.alpha_mode;
    material["alphaCutoff"] = mat.alpha_cutoff;
  }
  if (mat.normal_texture) material["normalTexture"] = {{"index", add_texture(*mat.normal_texture)}};
  while (bin.size() % 4) bin.push_back(0);
  nlohmann::json primitive;
  primitive["attributes"] = {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}};
  primitive["indices"] = 3;
  primitive["material"] = 0;
  nlohmann::json gltf;
  gltf["asset"] = {{"version", "2.0"}};
  gltf["scene"] = 0;
  gltf["scenes"] = nlohmann::json::array({nlohmann::json{{"nodes", {0}}}});
  gltf["nodes"] = nlohmann::json::array({nlohmann::json{{"mesh", 0}}});
  gltf["meshes"] =
      nlohmann::json::array({nlohmann::json{{"primitives", nlohmann::json::array({primitive})}}});
  gltf["materials"] = nlohmann::json::array({material});
  gltf["buffers"] = nlohmann::json::array({nlohmann::json{{"byteLength", bin.size()}}});
  gltf["bufferViews"] = views;
  gltf["accessors"] = accessors;
  if (!textures.empty()) {
    gltf["textures"] = textures;
    gltf["images"] = images;
    gltf["samplers"] =
        nlohmann::json::array({nlohmann::json{{"magFilter", 9729}, {"minFilter", 9987}}});
  }
  std::string json = gltf.dump();
  while (json.size() % 4) json.push_back(' ');
  const auto u32 = [](std::string* out, std::uint32_t v) {
    out->append(reinterpret_cast<const char*>(&v), 4);
  };
  std::string glb;
  u32(&glb, 0x46546C67);  // "glTF"
  u32(&glb, 2);
  u32(&glb, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  u32(&glb, static_cast<std::uint32_t>(json.size()));
  u32(&glb, 0x4E4F534A);  // "JSON"
  glb += json;
  u32(&glb, static_cast<std::uint32_t>(bin.size()));
  u32(&glb, 0x004E4942);  // "BIN"
  glb.append(reinterpret_cast<const char*>(bin.data()), bin.size());
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << glb;
}

}  // namespace cad2skill::testing
