#include "assets/mesh_loader.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <BRepPrimAPI_MakeBox.hxx>
#include <BRepPrimAPI_MakeCylinder.hxx>
#include <IGESControl_Controller.hxx>
#include <IGESControl_Writer.hxx>
#include <STEPControl_Writer.hxx>
#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>

#include <unistd.h>

#include <csignal>
#include <numbers>

#include "assets/import_guard.h"
#include "assets/primitives.h"
#include "core/error.h"
#include "core/io.h"
#include "tests/support/test_dir.h"

namespace cad2skill::assets {
namespace {

using ::testing::HasSubstr;

class MeshLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = cad2skill::testing::FreshTestDir("cad2skill_loader");
    // A 20 x 30 x 40 (mm) box as OBJ: the source every other format is exported from.
    box_obj_ = dir_ / "box.obj";
    WriteObj(MakeBox({20, 30, 40}), box_obj_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path Export(const std::string& format_id, const std::string& ext) {
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(box_obj_.string(), aiProcess_Triangulate);
    EXPECT_NE(scene, nullptr);
    Assimp::Exporter exporter;
    const auto out = dir_ / ("box." + ext);
    EXPECT_EQ(exporter.Export(scene, format_id, out.string()), AI_SUCCESS)
        << format_id << ": " << exporter.GetErrorString();
    return out;
  }

  std::filesystem::path dir_, box_obj_;
};

void ExpectBox(const Mesh& m, double sx, double sy, double sz) {
  const AxisBox b = Bounds(m);
  EXPECT_NEAR(b.Size().x(), sx, 1e-6);
  EXPECT_NEAR(b.Size().y(), sy, 1e-6);
  EXPECT_NEAR(b.Size().z(), sz, 1e-6);
  EXPECT_NEAR(std::abs(SignedVolume(m)), sx * sy * sz, 1e-6 * sx * sy * sz);
}

TEST_F(MeshLoaderTest, EveryAssimpFormatLoadsTheSameBoxInMetres) {
  const std::vector<std::pair<std::string, std::string>> formats = {
      {"stl", "stl"},  {"stlb", "stl"}, {"ply", "ply"},     {"plyb", "ply"}, {"gltf2", "gltf"},
      {"glb2", "glb"}, {"fbxa", "fbx"}, {"collada", "dae"}, {"3mf", "3mf"},
  };
  {
    LoadReport report;
    const Mesh m = LoadMesh(box_obj_, {}, &report);
    ExpectBox(m, 0.02, 0.03, 0.04);
    EXPECT_EQ(report.boundary_edges, 0u);
    EXPECT_EQ(m.normals.size(), m.positions.size());
  }
  for (const auto& [id, ext] : formats) {
    SCOPED_TRACE(id);
    const auto file = Export(id, ext);
    if (id == "stlb") std::filesystem::rename(file, dir_ / "box_binary.stl");
    const auto path = id == "stlb" ? dir_ / "box_binary.stl" : file;
    LoadReport report;
    const Mesh m = LoadMesh(path, {}, &report);
    ExpectBox(m, 0.02, 0.03, 0.04);
    EXPECT_EQ(report.boundary_edges, 0u);
    EXPECT_EQ(report.degenerate_removed, 0u);
  }
  // OFF has no assimp exporter: written by hand.
  const std::string off =
      "OFF\n8 6 0\n0 0 0\n20 0 0\n20 30 0\n0 30 0\n0 0 40\n20 0 40\n20 30 40\n0 30 40\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  WriteFileAtomic(dir_ / "box.off", off);
  ExpectBox(LoadMesh(dir_ / "box.off", {}), 0.02, 0.03, 0.04);
}

TEST_F(MeshLoaderTest, BinaryStlIsBinary) {
  const auto file = Export("stlb", "stl");
  const std::string bytes = ReadFile(file);
  ASSERT_GE(bytes.size(), 84u);
  EXPECT_EQ(bytes.size(), 84u + 50u * 12u);  // 80-byte header, count, 12 triangles
}

TEST_F(MeshLoaderTest, UnitsAndRecentring) {
  LoadOptions cm;
  cm.unit = Unit::kCentimetre;
  ExpectBox(LoadMesh(box_obj_, cm), 0.2, 0.3, 0.4);
  LoadOptions m;
  m.unit = Unit::kMetre;
  ExpectBox(LoadMesh(box_obj_, m), 20, 30, 40);
  LoadOptions in;
  in.unit = Unit::kInch;
  ExpectBox(LoadMesh(box_obj_, in), 20 * 0.0254, 30 * 0.0254, 40 * 0.0254);
  // Shift the box off-centre, then recentre.
  Mesh shifted = MakeBox({20, 30, 40});
  for (auto& p : shifted.positions) p += Eigen::Vector3f(100, 0, 20);
  WriteObj(shifted, dir_ / "shifted.obj");
  LoadOptions recenter;
  recenter.recenter = true;
  const AxisBox b = Bounds(LoadMesh(dir_ / "shifted.obj", recenter));
  EXPECT_NEAR(b.Center().norm(), 0, 1e-7);
  EXPECT_NEAR(Bounds(LoadMesh(dir_ / "shifted.obj", {})).Center().x(), 0.1, 1e-6);
  EXPECT_EQ(ParseUnit("mm"), Unit::kMillimetre);
  EXPECT_THROW(ParseUnit("ft"), Error);
}

TEST_F(MeshLoaderTest, StepAndIgesSolidsAreTessellated) {
  // A 10 x 20 x 30 mm box and a cylinder r = 10 mm, h = 25 mm, written by OpenCASCADE.
  const TopoDS_Shape box = BRepPrimAPI_MakeBox(10.0, 20.0, 30.0).Shape();
  STEPControl_Writer step;
  ASSERT_EQ(step.Transfer(box, STEPControl_AsIs), IFSelect_RetDone);
  ASSERT_EQ(step.Write((dir_ / "box.step").c_str()), IFSelect_RetDone);
  LoadReport report;
  const Mesh m = LoadMesh(dir_ / "box.step", {}, &report);
  ExpectBox(m, 0.01, 0.02, 0.03);
  EXPECT_EQ(report.format, "step");
  EXPECT_EQ(report.source_meshes, 6u);
  EXPECT_EQ(report.boundary_edges, 0u);

  const TopoDS_Shape cyl = BRepPrimAPI_MakeCylinder(10.0, 25.0).Shape();
  STEPControl_Writer step2;
  ASSERT_EQ(step2.Transfer(cyl, STEPControl_AsIs), IFSelect_RetDone);
  ASSERT_EQ(step2.Write((dir_ / "cyl.stp").c_str()), IFSelect_RetDone);
  LoadOptions fine;
  fine.linear_deflection_m = 1e-5;
  const Mesh c = LoadMesh(dir_ / "cyl.stp", fine, &report);
  const double exact = std::numbers::pi * 0.01 * 0.01 * 0.025;
  // A chord deviation of 0.01 mm on a 10 mm radius loses under 0.2% of the area.
  EXPECT_NEAR(SignedVolume(c), exact, exact * 0.002);
  EXPECT_LT(SignedVolume(c), exact);
  EXPECT_EQ(report.boundary_edges, 0u);

  IGESControl_Controller::Init();
  IGESControl_Writer iges("MM", 0);
  iges.AddShape(box);
  iges.ComputeModel();
  ASSERT_TRUE(iges.Write((dir_ / "box.igs").c_str()));
  const Mesh mi = LoadMesh(dir_ / "box.igs", {});
  const AxisBox bi = Bounds(mi);
  EXPECT_NEAR(bi.Size().x(), 0.01, 1e-6);
  EXPECT_NEAR(bi.Size().z(), 0.03, 1e-6);
  EXPECT_NEAR(std::abs(SignedVolume(mi)), 0.01 * 0.02 * 0.03, 1e-10);
}

TEST_F(MeshLoaderTest, BadInputGetsClearErrors) {
  const auto expect_error = [](const std::filesystem::path& p, const std::string& text) {
    try {
      LoadMesh(p, {});
      ADD_FAILURE() << "no error for " << p;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
      EXPECT_THAT(e.what(), HasSubstr(p.string()));
    }
  };
  expect_error(dir_ / "missing.obj", "mesh file not found");
  WriteFileAtomic(dir_ / "part.xyz", "1 2 3\n");
  expect_error(dir_ / "part.xyz", "unsupported mesh format '.xyz'");
  WriteFileAtomic(dir_ / "corrupt.stl", std::string("solid x\n garbage \x01\x02 here\n", 25));
  expect_error(dir_ / "corrupt.stl", "assimp");
  WriteFileAtomic(dir_ / "empty.obj", "# nothing\nv 0 0 0\n");
  expect_error(dir_ / "empty.obj", "assimp");
  {
    // Binary STL: floats reach the loader as stored, NaN included.
    std::string stl(80, ' ');
    const std::uint32_t count = 1;
    stl.append(reinterpret_cast<const char*>(&count), 4);
    const float tri[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, std::nanf(""), 1, 0};
    stl.append(reinterpret_cast<const char*>(tri), sizeof(tri));
    stl.append(2, '\0');
    WriteFileAtomic(dir_ / "nan.stl", stl);
    expect_error(dir_ / "nan.stl", "has non-finite coordinates");
  }
  WriteFileAtomic(dir_ / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
  expect_error(dir_ / "flat.obj", "degenerate");
  WriteFileAtomic(dir_ / "broken.step", "ISO-10303-21;\nHEADER;\nnot really\n");
  expect_error(dir_ / "broken.step", "STEP");
  std::filesystem::create_directories(dir_ / "folder.obj");
  expect_error(dir_ / "folder.obj", "not a regular file");
}

// The cases that crashed libassimp or made it spin (issue 21), and more: each is an error naming
// the file before assimp sees it.
TEST_F(MeshLoaderTest, DamagedPlyHeadersAndBodiesAreErrors) {
  const auto expect_error = [](const std::filesystem::path& p, const std::string& text) {
    try {
      LoadMesh(p, {});
      ADD_FAILURE() << "no error for " << p;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(text)) << p;
      EXPECT_THAT(e.what(), HasSubstr(p.string()));
    }
  };
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n";
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  // A valid one loads (the guard does not refuse good files).
  WriteFileAtomic(dir_ / "good.ply", header + "end_header\n" + body);
  EXPECT_EQ(LoadMesh(dir_ / "good.ply", {}).NumTriangles(), 1u);
  // ASCII without end_header (spun forever in assimp), cut inside its header.
  WriteFileAtomic(dir_ / "no_end.ply", header + body);
  expect_error(dir_ / "no_end.ply", "unknown header line");
  WriteFileAtomic(dir_ / "cut_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty flo");
  expect_error(dir_ / "cut_header.ply", "no 'end_header' line");
  // end_header misspelt in a binary file (crashed assimp).
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_headr\n";
  binary.append(200, '\x7f');
  WriteFileAtomic(dir_ / "misspelt.ply", binary);
  expect_error(dir_ / "misspelt.ply", ":9: PLY header: unknown header line ('end_headr')");
  // ASCII missing its last bytes (loaded with a warning before).
  WriteFileAtomic(dir_ / "cut_body.ply", header + "end_header\n" + body.substr(0, body.size() - 3));
  expect_error(dir_ / "cut_body.ply", "ends inside element 'face' row 1 of 1");
  WriteFileAtomic(dir_ / "word.ply", header + "end_header\n0 0 zero\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_error(dir_ / "word.ply",
               ":10: PLY value 'zero' of element 'vertex' row 1 is not a number");
  // Binary declaring more than it holds.
  std::string big =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  big.append(36, '\0');
  WriteFileAtomic(dir_ / "big.ply", big);
  expect_error(dir_ / "big.ply", "element 'vertex' needs 4000000000 rows of 12 bytes");
  std::string lists =
      "ply\nformat binary_little_endian 1.0\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n";
  lists += std::string("\x03", 1) + std::string(12, '\0') + std::string("\x03", 1);
  WriteFileAtomic(dir_ / "lists.ply", lists);
  expect_error(dir_ / "lists.ply", "ends inside element 'face' row 2 of 2");
  WriteFileAtomic(dir_ / "type.ply",
                  "ply\nformat ascii 1.0\nelement vertex 1\nproperty float3 x\n"
                  "end_header\n0\n");
  expect_error(dir_ / "type.ply", ":4: PLY header: unknown property type 'float3'");
  WriteFileAtomic(dir_ / "count.ply", "ply\nformat ascii 1.0\nelement vertex -3\nend_header\n");
  expect_error(dir_ / "count.ply", "element count '-3' is not a whole number");
  WriteFileAtomic(dir_ / "magic.ply", "PLY!\n");
  expect_error(dir_ / "magic.ply", "not a PLY file");
}

TEST(ImportGuard, ACrashAHangAndAnErrorInTheImporterBecomeErrorsNamingTheFile) {
  const std::filesystem::path f = "/parts/bad.ply";
  const auto message = [&](const std::function<ImportResult()>& import, double timeout_s) {
    try {
      ImportInChild(f, "assimp", timeout_s, import);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string crash = message(
      [] {
        std::raise(SIGSEGV);
        return ImportResult{};
      },
      30);
  EXPECT_THAT(crash, HasSubstr("/parts/bad.ply: the mesh importer (assimp) crashed"));
  EXPECT_THAT(crash, HasSubstr("SIGSEGV"));
  const std::string hang = message(
      [] {
        for (;;) pause();
        return ImportResult{};
      },
      0.5);
  EXPECT_THAT(hang, HasSubstr("/parts/bad.ply: the mesh importer (assimp) did not finish within "
                              "0.5 s"));
  EXPECT_EQ(message([]() -> ImportResult { throw Error("x.ply: assimp: no faces"); }, 30),
            "x.ply: assimp: no faces");
  // What the child makes arrives whole.
  ImportResult made;
  made.mesh = MakeBox({1, 2, 3});
  made.source_meshes = 7;
  const ImportResult got = ImportInChild(f, "assimp", 30, [&] { return made; });
  EXPECT_EQ(got.source_meshes, 7u);
  EXPECT_EQ(got.mesh.positions, made.mesh.positions);
  EXPECT_EQ(got.mesh.normals, made.mesh.normals);
  EXPECT_EQ(got.mesh.uvs, made.mesh.uvs);
  EXPECT_EQ(got.mesh.triangles, made.mesh.triangles);
}

TEST_F(MeshLoaderTest, DegenerateTrianglesAreDroppedAndOpenMeshesCounted) {
  std::string obj = ReadFile(box_obj_);
  obj += "v 0 0 0\nv 1 0 0\nv 2 0 0\n";
  const int n = 25;  // the box has 24 vertices; the three new ones are 25, 26, 27
  obj +=
      "f " + std::to_string(n) + " " + std::to_string(n + 1) + " " + std::to_string(n + 2) + "\n";
  WriteFileAtomic(dir_ / "degenerate.obj", obj);
  LoadReport report;
  const Mesh m = LoadMesh(dir_ / "degenerate.obj", {}, &report);
  EXPECT_EQ(report.degenerate_removed, 1u);
  EXPECT_EQ(m.NumTriangles(), 12u);

  WriteFileAtomic(dir_ / "open.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\n");
  LoadMesh(dir_ / "open.obj", {}, &report);
  EXPECT_GT(report.boundary_edges, 0u);
}

// The materials a file names, per material: its values, the triangles that use it, and its
// textures with whether they are there. Formats without materials show the importer's default.
TEST_F(MeshLoaderTest, MaterialsAndTexturesAreListed) {
  const auto obj = dir_ / "part.obj";
  WriteFileAtomic(obj,
                  "mtllib part.mtl\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nv 0 0 10\n"
                  "vt 0 0\nvt 1 0\nvt 1 1\nusemtl red\nf 1/1 2/2 3/3\nf 1/1 3/3 4/3\n"
                  "usemtl label\nf 1/1 2/2 5/3\n");
  WriteFileAtomic(dir_ / "part.mtl",
                  "newmtl red\nKd 0.8 0.1 0.1\nnewmtl label\nKd 1 1 1\nd 0.5\n"
                  "map_Kd textures/checker.png\nmap_bump missing_normal.png\n");
  std::filesystem::create_directories(dir_ / "textures");
  WriteFileAtomic(dir_ / "textures" / "checker.png", "not decoded here");
  LoadReport report;
  const Mesh mesh = LoadMesh(obj, {}, &report);
  ASSERT_EQ(report.materials.size(), 2u);
  // Each triangle names its material: the two of `red`, then the one of `label`.
  ASSERT_EQ(mesh.triangle_materials.size(), 3u);
  std::vector<std::uint32_t> uses(mesh.triangle_materials.begin(), mesh.triangle_materials.end());
  std::sort(uses.begin(), uses.end());
  EXPECT_EQ(uses, (std::vector<std::uint32_t>{0, 0, 1}));
  EXPECT_FALSE(report.materials[0].importer_default);
  const MaterialInfo& red = report.materials[0];
  const MaterialInfo& label = report.materials[1];
  EXPECT_EQ(red.name, "red");
  EXPECT_EQ(red.triangles, 2u);
  EXPECT_NEAR(red.base_color[0], 0.8, 1e-6);
  EXPECT_NEAR(red.base_color[1], 0.1, 1e-6);
  EXPECT_TRUE(red.textures.empty());
  EXPECT_EQ(label.name, "label");
  EXPECT_EQ(label.triangles, 1u);
  EXPECT_NEAR(label.opacity, 0.5, 1e-6);
  ASSERT_EQ(label.textures.size(), 2u);
  EXPECT_EQ(label.textures[0].kind, "base_color");
  EXPECT_EQ(label.textures[0].path, "textures/checker.png");
  EXPECT_TRUE(label.textures[0].found);
  EXPECT_FALSE(label.textures[0].embedded);
  EXPECT_EQ(label.textures[1].kind, "bump");
  EXPECT_FALSE(label.textures[1].found);

  LoadReport stl;
  LoadMesh(Export("stlb", "stl"), {}, &stl);
  ASSERT_EQ(stl.materials.size(), 1u);
  EXPECT_EQ(stl.materials[0].triangles, 12u);
  EXPECT_TRUE(stl.materials[0].importer_default);  // no materials of its own
  EXPECT_TRUE(stl.materials[0].textures.empty());
}

}  // namespace
}  // namespace cad2skill::assets
