// Bad input as a user types it (issue 21's sweep): each case runs one command on one damaged or
// absurd input and must end with a clear error (exit code 1 or 2, the file named, the expected
// words), never a crash, a hang, a silent success or a file written outside its folder.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "assets/primitives.h"
#include "core/config.h"
#include "core/io.h"
#include "detect/onnx_builder.h"
#include "tests/support/cli_runner.h"
#include "tests/support/onnx_models.h"

namespace cad2skill {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct Case {
  std::string name;
  std::string args;      // with {D} for the test folder
  std::string file;      // the input the error must name (relative to {D})
  std::string expected;  // words the error must hold
};

std::set<std::string> Listing(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel.rfind("out", 0) == 0 || rel == "stdout.txt" || rel == "stderr.txt") continue;
    out.insert(rel);
  }
  return out;
}

void Write(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary) << bytes;
}

TEST(BadInputSweep, EveryCaseIsAClearErrorNamingTheFile) {
  const fs::path d = fs::temp_directory_path() / ("cad2skill_sweep_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string ply_header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n";
  const std::string ply_body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::string misspelt =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nend_headr\n";
  misspelt.append(64, '\x7f');
  Write(d / "misspelt.ply", misspelt);
  Write(d / "cut_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty flo");
  Write(d / "no_end.ply", ply_header + ply_body);
  Write(d / "cut_body.ply", ply_header + "end_header\n" + ply_body.substr(0, ply_body.size() - 4));
  // A 20,000 km cube in millimetres, in a config.
  assets::WriteObj(assets::MakeBox({2e10, 2e10, 2e10}), d / "huge.obj");
  Write(d / "huge.yaml", "objects:\n  - {name: huge, mesh: huge.obj, unit: mm}\n");
  // A config over the size limit.
  std::string big = "objects: [";
  while (big.size() <= kMaxYamlBytes) big += "{}, ";
  Write(d / "big.yaml", big + "{}]\n");
  // A cut JPEG and a model to run on it.
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", cv::Mat(48, 64, CV_8UC3, cv::Scalar(20, 90, 200)), jpeg);
  Write(d / "cut.jpg",
        std::string(jpeg.begin(), jpeg.begin() + static_cast<long>(jpeg.size() / 2)));
  {
    constexpr int kSize = 64, kC = 6;
    const std::vector<float> v(static_cast<std::size_t>(kC * detect::NumAnchors(kSize)), 0.0f);
    Write(d / "model.onnx", testing::ConstantOutputModel(kSize, kC, v, "{0: 'a'}"));
  }
  // A data.yaml whose class id is not a number.
  fs::create_directories(d / "ds/images/val");
  Write(d / "ds/data.yaml", "path: .\nval: images/val\nnames:\n  0: a\n  one: b\n");
  // Scene files: a negative index, a number out of range, another scene than the name says.
  fs::create_directories(d / "scenes");
  Write(d / "scenes/scene_0000.json",
        "{\"format\": \"cad2skill.scene/1\", \"scene\": -7, \"seed\": 1, \"config_hash\": \"x\"}");
  fs::create_directories(d / "scenes2");
  Write(d / "scenes2/scene_0001.json", "{\"format\": \"cad2skill.scene/1\", \"scene\": 1e999}");
  // A ROS bag whose connection record has no topic (found by fuzzing).
  fs::copy_file(
      fs::path(CAD2SKILL_SOURCE_DIR) / "fuzz/corpus/bag/crash-connection-without-topic.bag",
      d / "notopic.bag");

  // A task model whose grasp frame is 1e300 (was cast to int: undefined, a silently wrong frame).
  {
    std::string task = ReadFile(fs::path(CAD2SKILL_SOURCE_DIR) / "fuzz/corpus/task_json/good.json");
    const std::string key = "\"grasp_frame\": ";
    const auto at = task.find(key);
    ASSERT_NE(at, std::string::npos);
    const auto end = task.find_first_of(",\n}", at + key.size());
    task.replace(at + key.size(), end - at - key.size(), "1e300");
    Write(d / "task.json", task);
  }
  // A dataset manifest whose scene count is a string.
  fs::create_directories(d / "fin");
  Write(d / "fin/manifest.json",
        "{\"tool\": \"cad2skill\", \"version\": \"0.1.0\", \"command\": \"generate\", \"seed\": 1, "
        "\"config_hash\": \"x\", \"scenes\": \"48\", \"views\": 1, \"spp\": 1, \"renderer\": "
        "\"raster\", \"size\": [8, 8], \"names\": [\"a\"]}");

  // Configs: a mesh that does not exist, an integer bound no int64 holds, a key given twice, a
  // fractional count; a valid one for the --set cases.
  const std::string star = std::string(CAD2SKILL_SOURCE_DIR) + "/assets/objects/star.obj";
  Write(d / "missing_mesh.yaml", "objects:\n  - {name: a, mesh: nothere.obj}\n");
  Write(d / "int1e300.yaml",
        "objects:\n  - {name: a, mesh: " + star + ", instances: {integers: [0, 1e300]}}\n");
  Write(d / "dup.yaml", "seed: 1\nseed: 2\nobjects:\n  - {name: a, mesh: " + star + "}\n");
  Write(d / "frac.yaml", "objects:\n  - {name: a, mesh: " + star + ", instances: 1.5}\n");
  Write(d / "ok.yaml", "objects:\n  - {name: a, mesh: " + star + "}\n");
  // An image whose header claims 60000 x 60000 pixels.
  {
    std::vector<uchar> png;
    cv::imencode(".png", cv::Mat(2, 2, CV_8UC3, cv::Scalar(1, 2, 3)), png);
    // IHDR's width and height: bytes 16-23, big-endian (the chunk's CRC no longer matches).
    for (int k = 0; k < 2; ++k) {
      const std::uint32_t v = 60000;
      for (int b = 0; b < 4; ++b) png[16 + 4 * k + b] = static_cast<uchar>(v >> (24 - 8 * b));
    }
    Write(d / "huge.png", std::string(png.begin(), png.end()));
  }
  // A labelled frame whose label coordinates are 1e30.
  fs::create_directories(d / "ds2/images/val");
  fs::create_directories(d / "ds2/labels/val");
  cv::imwrite((d / "ds2/images/val/f.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(9)));
  Write(d / "ds2/labels/val/f.txt", "0 1e30 0.1 0.2 0.1 0.2 0.2 0.1 0.2\n");
  Write(d / "ds2/data.yaml", "path: .\nval: images/val\nnames:\n  0: a\n");
  // A dataset folder of another run (another config's manifest).
  fs::create_directories(d / "out/gen");
  Write(d / "out/gen/manifest.json",
        "{\"tool\": \"cad2skill\", \"version\": \"0.1.0\", \"command\": \"generate\", \"seed\": 9, "
        "\"config_hash\": \"other\", \"scenes\": 1, \"views\": 1, \"spp\": 1, \"renderer\": "
        "\"raster\", \"size\": [8, 8], \"names\": [\"a\"]}");
  // A trajectory CSV for the DMP cases.
  Write(d / "hand.csv", "time_s,x,y,z\n0,0,0,0\n0.1,0.1,0,0\n0.2,0.2,0,0\n0.3,0.3,0,0\n");

  // A demonstration folder whose record is not JSON.
  fs::create_directories(d / "out/demo");
  Write(d / "out/demo/demo.json", "{not json");

  const std::vector<Case> cases = {
      {"misspelt PLY header", "mesh-info {D}/misspelt.ply", "misspelt.ply",
       "PLY header: unknown header line ('end_headr')"},
      {"PLY cut in its header", "mesh-info {D}/cut_header.ply", "cut_header.ply",
       "no 'end_header' line"},
      {"ASCII PLY without end_header", "mesh-info {D}/no_end.ply", "no_end.ply",
       "unknown header line ('0 0 0')"},
      {"ASCII PLY missing its last bytes", "mesh-info {D}/cut_body.ply", "cut_body.ply",
       "ends inside element 'face' row 1 of 1"},
      {"a 20,000 km cube", "drop --config {D}/huge.yaml --scenes 1 --out {D}/out/drop", "huge.obj",
       "larger than half the room"},
      {"a config over 1 MiB", "validate-config {D}/big.yaml", "big.yaml", "a config is at most"},
      {"a cut JPEG in detect", "detect --model {D}/model.onnx {D}/cut.jpg --out {D}/out/det",
       "cut.jpg", "JPEG file is cut short"},
      {"a class id that is not a number",
       "val --model {D}/model.onnx --data {D}/ds/data.yaml --out {D}/out/val", "data.yaml",
       "bad conversion"},
      {"a scene file with \"scene\": -7", "render --scene {D}/scenes --out {D}/out/render",
       "scene_0000.json", "-7 is not a scene index"},
      {"a JSON number out of range", "render --scene {D}/scenes2 --out {D}/out/render2",
       "scene_0001.json", "not valid JSON"},
      {"a bag connection without a topic", "recording info {D}/notopic.bag", "notopic.bag",
       "has no 'topic' field"},
      {"a task model with a grasp frame of 1e300",
       "plan --task {D}/task.json --start 0.3,0,0.3 --out {D}/out/plan", "task.json",
       "'grasp_frame' is 1e+300, not a frame number"},
      {"a dataset manifest with a scene count that is a string", "finalize {D}/fin",
       "manifest.json", "key 'scenes': \"48\" is not a count of at least 1"},
      {"a demonstration record that is not JSON",
       "simulate-demo --config " + std::string(CAD2SKILL_SOURCE_DIR) +
           "/configs/demo_paper.yaml --out {D}/out/demo",
       "demo.json", "not a demonstration record"},
      {"a mesh that does not exist", "validate-config {D}/missing_mesh.yaml", "missing_mesh.yaml:2",
       "no such file"},
      {"an integer bound of 1e300", "validate-config {D}/int1e300.yaml", "int1e300.yaml:2",
       "integers of at most 2^53"},
      {"a YAML key given twice", "validate-config {D}/dup.yaml", "dup.yaml:2:1", "given twice"},
      {"a fractional instance count", "validate-config {D}/frac.yaml", "frac.yaml:2",
       "counts are whole numbers, got 1.5"},
      {"--set with no value", "validate-config {D}/ok.yaml --set seed=", "--set seed=", "no value"},
      {"--set of an unknown key", "validate-config {D}/ok.yaml --set nonexist.key=1",
       "--set nonexist.key=1", "unknown key"},
      {"a folder as the config", "validate-config {D}/scenes", "scenes", "is a folder"},
      {"an unknown command", "frobnicate", "frobnicate", "unknown command"},
      {"a basis count of 2e9", "dmp fit --csv {D}/hand.csv --basis 2000000000 --out {D}/out/d.json",
       "--basis", "not in range"},
      {"a negative ridge", "dmp fit --csv {D}/hand.csv --ridge -1 --out {D}/out/d.json", "--ridge",
       "not in range"},
      {"a validation share of 1e6",
       "export --from bop {D}/scenes --val-fraction 1000000 --out {D}/out/exp", "--val-fraction",
       "not in range"},
      {"zero views", "generate --config {D}/ok.yaml --scenes 1 --views 0 --out {D}/out/g0",
       "--views", "not in range"},
      {"a learning rate of nan", "train --data {D}/ds2/data.yaml --lr0 nan --out {D}/out/t",
       "--lr0", "not in range"},
      {"a confidence of nan",
       "detect --model {D}/model.onnx --conf nan {D}/cut.jpg --out {D}/out/d", "--conf",
       "not in range"},
      {"an image of 60000 x 60000 pixels",
       "detect --model {D}/model.onnx {D}/huge.png --out {D}/out/det2", "huge.png", "60000"},
      {"label coordinates of 1e30",
       "val --model {D}/model.onnx --data {D}/ds2/data.yaml --out {D}/out/val2", "f.txt:1",
       "corner coordinate 1e+30 is not normalised"},
      {"resuming into another run's dataset",
       "generate --config {D}/ok.yaml --scenes 1 --views 1 --size 32x24 --out {D}/out/gen",
       "out/gen: made by a run with other settings", "Resuming would mix two datasets"},
  };
  const auto before = Listing(d);
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::string args = c.args;
    for (auto at = args.find("{D}"); at != std::string::npos; at = args.find("{D}"))
      args.replace(at, 3, d.string());
    const auto r = testing::RunCli(d, args);
    EXPECT_TRUE(r.code == 1 || r.code == 2) << "exit " << r.code << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.file));
    EXPECT_THAT(r.err, HasSubstr(c.expected));
    EXPECT_EQ(Listing(d), before) << "a file was written outside the command's --out";
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace cad2skill
