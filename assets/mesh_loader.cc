#include "assets/mesh_loader.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include <assimp/GltfMaterial.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>
#include <assimp/Importer.hpp>

#include "assets/import_guard.h"
#include "assets/occt_import.h"
#include "core/error.h"
#include "core/log.h"

namespace cad2skill::assets {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool AnyTextureCoords(const aiScene& scene) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m)
    if (scene.mMeshes[m]->HasTextureCoords(0)) return true;
  return false;
}

// Appends the node's meshes and its children's; each triangle's material is the assimp index
// (made compact by the caller). With `uvs`, a mesh without texture coordinates gets (0, 0).
void AppendNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent, bool uvs,
                Mesh& out, std::size_t* meshes, std::vector<std::size_t>* material_triangles) {
  const aiMatrix4x4 world = parent * node.mTransformation;
  aiMatrix3x3 normal_matrix(world);
  normal_matrix.Inverse().Transpose();
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
    if (!(mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    Mesh part;
    part.positions.reserve(mesh.mNumVertices);
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = world * mesh.mVertices[v];
      part.positions.emplace_back(p.x, p.y, p.z);
    }
    if (mesh.HasNormals()) {
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        aiVector3D n = normal_matrix * mesh.mNormals[v];
        n.Normalize();
        part.normals.emplace_back(n.x, n.y, n.z);
      }
    }
    if (mesh.HasTextureCoords(0)) {
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        part.uvs.emplace_back(mesh.mTextureCoords[0][v].x, mesh.mTextureCoords[0][v].y);
      }
    } else if (uvs) {
      part.uvs.assign(mesh.mNumVertices, Eigen::Vector2f::Zero());
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines left by SortByPType
      part.triangles.emplace_back(face.mIndices[0], face.mIndices[1], face.mIndices[2]);
    }
    if (part.triangles.empty()) continue;
    part.triangle_materials.assign(part.triangles.size(), mesh.mMaterialIndex);
    ++*meshes;
    if (mesh.mMaterialIndex < material_triangles->size())
      (*material_triangles)[mesh.mMaterialIndex] += part.triangles.size();
    if (out.positions.empty()) {
      out = std::move(part);
    } else {
      AppendMesh(out, part);
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    AppendNode(scene, *node.mChildren[c], world, uvs, out, meshes, material_triangles);
  }
}

// What `mesh-info` lists of a material: the PBR values where the file has them (glTF), else the
// classic ones, and every texture it names with whether it is there.
MaterialInfo ReadMaterial(const aiScene& scene, const aiMaterial& m,
                          const std::filesystem::path& file) {
  MaterialInfo info;
  aiString name;
  if (m.Get(AI_MATKEY_NAME, name) == AI_SUCCESS) info.name = name.C_Str();
  info.importer_default = info.name == AI_DEFAULT_MATERIAL_NAME;
  aiColor4D c;
  if (m.Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS ||
      m.Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS)
    info.base_color = {c.r, c.g, c.b, c.a};
  ai_real v = 0;
  if (m.Get(AI_MATKEY_METALLIC_FACTOR, v) == AI_SUCCESS) info.metallic = v;
  if (m.Get(AI_MATKEY_ROUGHNESS_FACTOR, v) == AI_SUCCESS) info.roughness = v;
  aiColor3D e;
  if (m.Get(AI_MATKEY_COLOR_EMISSIVE, e) == AI_SUCCESS) info.emissive = {e.r, e.g, e.b};
  if (m.Get(AI_MATKEY_OPACITY, v) == AI_SUCCESS) info.opacity = v;
  aiString alpha_mode;
  if (m.Get(AI_MATKEY_GLTF_ALPHAMODE, alpha_mode) == AI_SUCCESS)
    info.alpha_mode = alpha_mode.C_Str();
  if (m.Get(AI_MATKEY_GLTF_ALPHACUTOFF, v) == AI_SUCCESS) info.alpha_cutoff = v;
  const std::pair<aiTextureType, const char*> kinds[] = {
      {aiTextureType_BASE_COLOR, "base_color"},
      {aiTextureType_DIFFUSE, "base_color"},
      {aiTextureType_NORMALS, "normal"},
      {aiTextureType_HEIGHT, "bump"},                 // OBJ's map_bump / bump
      {aiTextureType_UNKNOWN, "metallic_roughness"},  // glTF's metallicRoughnessTexture
      {aiTextureType_METALNESS, "metallic"},
      {aiTextureType_DIFFUSE_ROUGHNESS, "roughness"},
      {aiTextureType_OPACITY, "opacity"},
      {aiTextureType_EMISSIVE, "emissive"},
  };
  for (const auto& [type, kind] : kinds) {
    for (unsigned k = 0; k < m.GetTextureCount(type); ++k) {
      aiString path;
      if (m.GetTexture(type, k, &path) != AI_SUCCESS) continue;
      TextureRef t;
      t.kind = kind;
      t.path = path.C_Str();
      // One file named twice (glTF's base colour is also its diffuse texture) is listed once.
      if (std::any_of(info.textures.begin(), info.textures.end(),
                      [&](const TextureRef& o) { return o.path == t.path && o.kind == t.kind; }))
        continue;
      if (const aiTexture* embedded = scene.GetEmbeddedTexture(path.C_Str())) {
        t.embedded = true;
        // A compressed one is mWidth bytes of an image file; a raw one mWidth x mHeight texels.
        const std::size_t bytes = embedded->mHeight == 0
                                      ? embedded->mWidth
                                      : std::size_t{4} * embedded->mWidth * embedded->mHeight;
        const auto* data = reinterpret_cast<const std::uint8_t*>(embedded->pcData);
        t.embedded_data.assign(data, data + bytes);
        t.embedded_width = static_cast<int>(embedded->mWidth);
        t.embedded_height = static_cast<int>(embedded->mHeight);
      }
      std::error_code ec;
      t.found = t.embedded || std::filesystem::is_regular_file(file.parent_path() / t.path, ec);
      info.textures.push_back(std::move(t));
    }
  }
  return info;
}

Mesh LoadWithAssimp(const std::filesystem::path& file, std::size_t* meshes,
                    std::vector<MaterialInfo>* materials) {
  Assimp::Importer importer;
  // Keep lines and points out; keep the file's normals (none are generated here).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(file.string(), 0);
  if (!scene || !scene->mRootNode) {
    throw Error(fmt::format("{}: assimp: {}", file.string(), importer.GetErrorString()));
  }
  // Check coordinates before post-processing: vertex joining would hide a NaN.
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& mesh = *scene->mMeshes[m];
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw Error(fmt::format("{}: vertex {} of mesh {} has non-finite coordinates ({}, {}, {})",
                                file.string(), v, m, p.x, p.y, p.z));
      }
    }
  }
  scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                       aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene || !scene->mRootNode) {
    throw Error(fmt::format("{}: assimp: {}", file.string(), importer.GetErrorString()));
  }
  Mesh out;
  std::vector<std::size_t> material_triangles(scene->mNumMaterials, 0);
  AppendNode(*scene, *scene->mRootNode, aiMatrix4x4(), AnyTextureCoords(*scene), out, meshes,
             &material_triangles);
  // The materials the triangles use, in the file's order; triangles index that list.
  std::vector<std::uint32_t> compact(scene->mNumMaterials, 0);
  for (unsigned k = 0; k < scene->mNumMaterials; ++k) {
    if (material_triangles[k] == 0) continue;  // e.g. assimp's default material, unused
    MaterialInfo info = ReadMaterial(*scene, *scene->mMaterials[k], file);
    info.triangles = material_triangles[k];
    compact[k] = static_cast<std::uint32_t>(materials->size());
    materials->push_back(std::move(info));
  }
  for (auto& m : out.triangle_materials) m = m < compact.size() ? compact[m] : 0;
  if (out.triangle_materials.size() != out.triangles.size()) out.triangle_materials.clear();
  return out;
}

}  // namespace

Unit ParseUnit(std::string_view name) {
  if (name == "mm") return Unit::kMillimetre;
  if (name == "cm") return Unit::kCentimetre;
  if (name == "m") return Unit::kMetre;
  if (name == "in") return Unit::kInch;
  throw Error(fmt::format("unknown unit '{}' (valid: mm, cm, m, in)", name));
}

std::string_view UnitName(Unit unit) {
  switch (unit) {
    case Unit::kMillimetre:
      return "mm";
    case Unit::kCentimetre:
      return "cm";
    case Unit::kMetre:
      return "m";
    case Unit::kInch:
      return "in";
  }
  return "?";
}

double MetresPerUnit(Unit unit) {
  switch (unit) {
    case Unit::kMillimetre:
      return 0.001;
    case Unit::kCentimetre:
      return 0.01;
    case Unit::kMetre:
      return 1.0;
    case Unit::kInch:
      return 0.0254;
  }
  return 1.0;
}

const std::vector<std::string>& SupportedExtensions() {
  static const std::vector<std::string> kExtensions = {".obj", ".stl",  ".ply", ".gltf", ".glb",
                                                       ".fbx", ".dae",  ".3mf", ".off",  ".step",
                                                       ".stp", ".iges", ".igs"};
  return kExtensions;
}

Mesh LoadMesh(const std::filesystem::path& file, const LoadOptions& options, LoadReport* report) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    throw Error(fmt::format("{}: mesh file not found", file.string()));
  }
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw Error(fmt::format("{}: not a regular file", file.string()));
  }
  const std::string ext = Lower(file.extension().string());
  const auto& supported = SupportedExtensions();
  if (std::find(supported.begin(), supported.end(), ext) == supported.end()) {
    throw Error(fmt::format("{}: unsupported mesh format '{}' (supported: {})", file.string(), ext,
                            fmt::join(supported, " ")));
  }

  LoadReport local;
  LoadReport& r = report ? *report : local;
  r = LoadReport{};
  r.format = ext.substr(1);
  Mesh mesh;
  double scale = MetresPerUnit(options.unit);
  if (ext == ".step" || ext == ".stp" || ext == ".iges" || ext == ".igs") {
    const bool step = ext == ".step" || ext == ".stp";
    // OpenCASCADE converts the file's declared units to millimetres.
    ImportResult imported = ImportInChild(file, "OpenCASCADE", options.import_timeout_s, [&] {
      ImportResult i;
      i.mesh = TessellateCad(file, step ? CadFormat::kStep : CadFormat::kIges,
                             options.linear_deflection_m * 1000.0, options.angular_deflection_rad,
                             &i.source_meshes);
      return i;
    });
    mesh = std::move(imported.mesh);
    r.source_meshes = imported.source_meshes;
    scale = 0.001;
  } else {
    if (ext == ".ply") CheckPlyHeader(file);
    ImportResult imported = ImportInChild(file, "assimp", options.import_timeout_s, [&] {
      ImportResult i;
      i.mesh = LoadWithAssimp(file, &i.source_meshes, &i.materials);
      return i;
    });
    mesh = std::move(imported.mesh);
    r.source_meshes = imported.source_meshes;
    r.materials = std::move(imported.materials);
  }
  if (mesh.triangles.empty()) {
    throw Error(fmt::format("{}: no triangles in file", file.string()));
  }
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    if (!mesh.positions[i].allFinite()) {
      throw Error(fmt::format("{}: vertex {} has non-finite coordinates ({}, {}, {})",
                              file.string(), i, mesh.positions[i].x(), mesh.positions[i].y(),
                              mesh.positions[i].z()));
    }
  }
  for (auto& p : mesh.positions) p *= static_cast<float>(scale);
  if (options.recenter) {
    const Eigen::Vector3f c = Bounds(mesh).Center().cast<float>();
    for (auto& p : mesh.positions) p -= c;
  }
  r.degenerate_removed = RemoveDegenerateTriangles(mesh);
  if (r.degenerate_removed > 0) {
    log::Warn("{}: dropped {} degenerate triangle(s)", file.string(), r.degenerate_removed);
  }
  if (mesh.triangles.empty()) {
    throw Error(fmt::format("{}: every triangle is degenerate", file.string()));
  }
  // Topology is judged on welded positions: STL and tessellated CAD store unshared vertices.
  const double size = Bounds(mesh).Size().maxCoeff();
  r.boundary_edges = CountBoundaryEdges(WeldVertices(mesh, std::max(1e-9, size * 1e-6)));
  if (r.boundary_edges > 0) {
    log::Warn(
        "{}: mesh is not closed ({} boundary or non-manifold edge(s)); volume and "
        "collision shapes may be approximate",
        file.string(), r.boundary_edges);
  }
  log::Debug("{}: {} triangles from {} mesh(es), {} format", file.string(), mesh.NumTriangles(),
             r.source_meshes, r.format);
  return mesh;
}

}  // namespace cad2skill::assets
