#include "detect/onnx_model.h"

#include <onnx/onnx_pb.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "detect/detector.h"
#include "detect/onnx_builder.h"
#include "tests/support/onnx_models.h"

namespace cad2skill::detect {
namespace {

using ::testing::HasSubstr;

std::filesystem::path TempDir() {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("cad2skill_onnx_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

cv::Mat Blob(const std::vector<int>& shape, float start = 0.1f, float step = 0.37f) {
  cv::Mat m(shape, CV_32F);
  float* p = m.ptr<float>();
  for (std::size_t i = 0; i < m.total(); ++i) p[i] = std::sin(start + step * static_cast<float>(i));
  return m;
}

// Runs a serialised model in OpenCV DNN; throws cv::Exception where OpenCV 4.6 cannot.
cv::Mat RunOpenCv(const std::string& bytes, const cv::Mat& input) {
  cv::dnn::Net net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  net.setInput(input);
  return net.forward().clone();
}

cv::Mat RunPatched(const std::string& bytes, const cv::Mat& input,
                   std::vector<std::string>* log = nullptr) {
  OnnxModel model = OnnxModel::FromBytes(bytes, "test.onnx");
  auto lines = model.PatchForOpenCv();
  if (log) *log = lines;
  return RunOpenCv(model.Serialize(), input);
}

TEST(OnnxPatch, StrideBroadcastConstantIsExpanded) {
  constexpr int kN = 6;
  for (const std::vector<std::int64_t>& cshape :
       {std::vector<std::int64_t>{1, kN}, std::vector<std::int64_t>{1, 1, kN}}) {
    for (const std::string op : {"Mul", "Add"}) {
      OnnxGraphBuilder b;
      b.Input("x", {1, 4, kN});
      std::vector<float> c(kN);
      for (int i = 0; i < kN; ++i)
        c[static_cast<std::size_t>(i)] = 8.0f * static_cast<float>(1 + i % 3);
      const std::string k = b.Initializer("strides", cshape, c);
      // A Sigmoid first, so the broadcast operand is a computed tensor as in the box decode.
      b.Node(op, {b.Node("Sigmoid", {"x"}), k}, {}, {"y"});
      b.Output("y", {1, 4, kN});
      const cv::Mat x = Blob({1, 4, kN});
      // OpenCV 4.6 fails on the original graph (in forward, or already at load).
      EXPECT_ANY_THROW(RunOpenCv(b.Serialize(), x)) << op;
      std::vector<std::string> log;
      const cv::Mat y = RunPatched(b.Serialize(), x, &log);
      ASSERT_EQ(y.total(), static_cast<std::size_t>(4 * kN));
      for (int r = 0; r < 4; ++r) {
        for (int i = 0; i < kN; ++i) {
          const float s = 1.0f / (1.0f + std::exp(-x.ptr<float>()[r * kN + i]));
          const float cv = c[static_cast<std::size_t>(i)];
          EXPECT_FLOAT_EQ(y.ptr<float>()[r * kN + i], op == "Mul" ? s * cv : s + cv);
        }
      }
      ASSERT_EQ(log.size(), 1u);
      EXPECT_THAT(log[0], HasSubstr("expanded 1 broadcast constant"));
      EXPECT_THAT(log[0], HasSubstr("(1, 4, 6)"));
    }
  }
}

TEST(OnnxPatch, PerChannelAndScalarConstantsAreLeftAlone) {
  OnnxGraphBuilder b;
  b.Input("x", {1, 4, 6});
  const std::string y = b.Node("Mul", {"x", b.Initializer("c", {1, 4, 1}, {1, 2, 3, 4})});
  b.Node("Add", {y, b.Initializer("s", {}, {0.5f})}, {}, {"out"});
  b.Output("out", {1, 4, 6});
  OnnxModel model = OnnxModel::FromBytes(b.Serialize(), "t");
  EXPECT_TRUE(model.PatchForOpenCv().empty());
}

// chunk(2, 1) as torch 1.13 exports it with a shape computation (symbolic_opset11 chunk and
// split): Shape -> Gather -> Add/Sub/Div -> Expand -> Concat -> Gather -> Add -> Slice.
std::string ChunkGraph() {
  OnnxGraphBuilder b;
  b.Input("x", {1, 8, 5});
  const std::string dim_size =
      b.Node("Gather", {b.Node("Shape", {"x"}), b.InitializerInt64("i1", {1}, {1})},
             {{"axis", std::int64_t{0}}});
  const std::string chunks = b.InitializerInt64("chunks", {1}, {2});
  const std::string minus1 = b.Node("Sub", {chunks, b.InitializerInt64("one", {1}, {1})});
  const std::string size = b.Node("Div", {b.Node("Add", {dim_size, minus1}), chunks});
  const std::string first = b.Node("Expand", {size, minus1});
  const std::string rest = b.Node("Sub", {dim_size, b.Node("Mul", {size, minus1})});
  const std::string splits = b.Node("Concat", {first, rest}, {{"axis", std::int64_t{0}}});
  const std::string axes = b.InitializerInt64("axes", {1}, {1});
  std::string start = b.InitializerInt64("zero", {1}, {0});
  std::vector<std::string> parts;
  for (int i = 0; i < 2; ++i) {
    const std::string len =
        b.Node("Gather", {splits, b.InitializerInt64(b.UniqueName("i"), {1}, {i})},
               {{"axis", std::int64_t{0}}});
    const std::string end = b.Node("Add", {start, len});
    parts.push_back(b.Node("Slice", {"x", start, end, axes}));
    start = end;
  }
  b.Node("Mul", {parts[0], parts[1]}, {}, {"y"});
  b.Output("y", {1, 4, 5});
  return b.Serialize();
}

TEST(OnnxPatch, ChunkShapeComputationIsFoldedIntoStaticSlices) {
  const cv::Mat x = Blob({1, 8, 5});
  EXPECT_ANY_THROW(RunOpenCv(ChunkGraph(), x));
  std::vector<std::string> log;
  const cv::Mat y = RunPatched(ChunkGraph(), x, &log);
  ASSERT_EQ(y.total(), 20u);
  for (int i = 0; i < 20; ++i)
    EXPECT_FLOAT_EQ(y.ptr<float>()[i], x.ptr<float>()[i] * x.ptr<float>()[20 + i]);
  ASSERT_FALSE(log.empty());
  EXPECT_THAT(log[0], HasSubstr("folded 13 integer shape node(s)"));
  EXPECT_THAT(log[0], HasSubstr("Shape x1"));
  EXPECT_THAT(log[0], HasSubstr("Expand x1"));
}

TEST(OnnxPatch, IdentityNodesAreRemoved) {
  // Two 1x1 convolutions sharing one weight through Identity nodes, as torch exports them.
  OnnxGraphBuilder b;
  b.Input("x", {1, 2, 3, 3});
  const std::string w = b.Initializer("w", {2, 2, 1, 1}, {1.0f, 2.0f, -1.0f, 0.5f});
  const std::string w1 = b.Node("Identity", {w});
  const std::string w2 = b.Node("Identity", {w});
  const std::string y =
      b.Node("Conv", {"x", w1}, {{"kernel_shape", std::vector<std::int64_t>{1, 1}}});
  b.Node("Conv", {y, w2}, {{"kernel_shape", std::vector<std::int64_t>{1, 1}}}, {"out"});
  b.Output("out", {1, 2, 3, 3});
  const cv::Mat x = Blob({1, 2, 3, 3});
  EXPECT_ANY_THROW(RunOpenCv(b.Serialize(), x));
  std::vector<std::string> log;
  const cv::Mat out = RunPatched(b.Serialize(), x, &log);
  const float W[2][2] = {{1.0f, 2.0f}, {-1.0f, 0.5f}};
  for (int p = 0; p < 9; ++p) {
    const float x0 = x.ptr<float>()[p], x1 = x.ptr<float>()[9 + p];
    const float y0 = W[0][0] * x0 + W[0][1] * x1, y1 = W[1][0] * x0 + W[1][1] * x1;
    EXPECT_NEAR(out.ptr<float>()[p], W[0][0] * y0 + W[0][1] * y1, 1e-6);
    EXPECT_NEAR(out.ptr<float>()[9 + p], W[1][0] * y0 + W[1][1] * y1, 1e-6);
  }
  ASSERT_FALSE(log.empty());
  EXPECT_THAT(log[0], HasSubstr("removed 2 Identity node(s)"));
}

TEST(OnnxPatch, YoloGraphWithAllThreePatternsMatchesTheCleanExport) {
  YoloGraphSpec spec;
  spec.num_classes = 2;
  spec.image_size = 64;
  spec.width = 0.125;
  spec.seed = 7;
  spec.stride_as_row = false;
  const std::string clean = BuildYoloGraph(spec);
  spec.stride_as_row = true;
  spec.chunk_as_slices = true;
  spec.identity_weights = true;
  const std::string stock = BuildYoloGraph(spec);
  const cv::Mat x = Blob({1, 3, 64, 64}, 0.3f, 0.011f) * 0.5 + 0.5;
  EXPECT_ANY_THROW(RunOpenCv(stock, x));
  const cv::Mat a = RunOpenCv(clean, x);
  std::vector<std::string> log;
  const cv::Mat b = RunPatched(stock, x, &log);
  ASSERT_EQ(a.dims, 3);
  EXPECT_EQ(a.size[1], 4 + 2 + 1);
  EXPECT_EQ(a.size[2], NumAnchors(64));
  ASSERT_EQ(a.total(), b.total());
  double max_rel = 0;
  for (std::size_t i = 0; i < a.total(); ++i) {
    const double va = a.ptr<float>()[i], vb = b.ptr<float>()[i];
    max_rel = std::max(max_rel, std::abs(va - vb) / std::max(1e-3, std::abs(va)));
  }
  EXPECT_LT(max_rel, 1e-5);
  ASSERT_EQ(log.size(), 3u);
  EXPECT_THAT(log[0], HasSubstr("Identity"));
  EXPECT_THAT(log[1], HasSubstr("folded"));
  EXPECT_THAT(log[2], HasSubstr("expanded 1 broadcast constant(s) to full shape (Mul"));
}

TEST(OnnxModelLoad, Errors) {
  const auto dir = TempDir();
  try {
    OnnxModel::Load(dir / "missing.onnx");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("not found"));
    EXPECT_THAT(e.what(), HasSubstr("missing.onnx"));
  }
  {
    std::ofstream(dir / "text.onnx") << "names: [a, b]\nthis is not a model\n";
    try {
      OnnxModel::Load(dir / "text.onnx");
      FAIL();
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr("text.onnx"));
      EXPECT_THAT(e.what(), HasSubstr("not an ONNX model"));
    }
  }
  std::filesystem::remove_all(dir);
}

// Found by the fuzzer (fuzz/corpus/onnx): a node without outputs was read out of bounds, and a
// zero stride crashed libonnx's shape inference (SIGFPE) in the process.
TEST(OnnxModelLoad, MalformedGraphsAreErrorsNamingTheFile) {
  {
    OnnxGraphBuilder b;
    b.Input("x", {1, 2, 3, 3});
    b.Node("Identity", {"x"}, {}, {"y"});
    b.Output("y", {1, 2, 3, 3});
    onnx::ModelProto m = b.model();
    m.mutable_graph()->mutable_node(0)->clear_output();
    try {
      OnnxModel::FromBytes(m.SerializeAsString(), "bad.onnx");
      FAIL();
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr("bad.onnx: not a valid ONNX graph: node 0"));
      EXPECT_THAT(e.what(), HasSubstr("op 'Identity') has no output"));
    }
  }
  OnnxGraphBuilder b;
  b.Input("x", {1, 2, 8, 8});
  const std::string w = b.Initializer("w", {2, 2, 1, 1}, {1.0f, 0.0f, 0.0f, 1.0f});
  b.Node("Conv", {"x", w},
         {{"kernel_shape", std::vector<std::int64_t>{1, 1}},
          {"strides", std::vector<std::int64_t>{0, 0}}},
         {"y"});
  b.Output("y", {1, 2, 8, 8});
  OnnxModel model = OnnxModel::FromBytes(b.Serialize(), "zero_stride.onnx");
  try {
    model.PatchForOpenCv();
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(),
                HasSubstr("zero_stride.onnx: ONNX shape inference (libonnx) crashed on this file "
                          "(SIGFPE)"));
  }
}

std::string ConstantOutputModel(int size, int channels, const std::vector<float>& values,
                                const std::string& names, bool dynamic = false,
                                int anchors_override = 0) {
  return cad2skill::testing::ConstantOutputModel(size, channels, values, names, "obb", dynamic,
                                                 anchors_override);
}

TEST(Detector, KnownOutputTensorDecodesToKnownBoxes) {
  constexpr int kSize = 64, kNc = 2, kC = 4 + kNc + 1;
  const int n = NumAnchors(kSize);
  std::vector<float> v(static_cast<std::size_t>(kC * n), 0.0f);
  const auto set = [&](int anchor, std::array<float, kC> row) {
    for (int r = 0; r < kC; ++r)
      v[static_cast<std::size_t>(r * n + anchor)] = row[static_cast<std::size_t>(r)];
  };
  set(0, {32, 20, 20, 10, 0.1f, 0.9f, 0.3f});  // class 1, kept
  set(1, {33, 20, 20, 10, 0.1f, 0.8f, 0.3f});  // overlaps anchor 0: suppressed
  set(2, {10, 40, 8, 12, 0.6f, 0.2f, 0.0f});   // class 0; w < h is regularised
  set(3, {50, 50, 8, 8, 0.25f, 0.1f, 0.0f});   // exactly at conf: not a candidate
  const auto dir = TempDir();
  const auto path = dir / "const.onnx";
  {
    std::ofstream f(path, std::ios::binary);
    f << ConstantOutputModel(kSize, kC, v, "{0: 'cuboid', 1: 'star'}");
  }
  Detector det = Detector::Load(path);
  EXPECT_EQ(det.task(), ModelTask::kObb);
  EXPECT_THAT(det.names(), ::testing::ElementsAre("cuboid", "star"));
  // A 128 x 96 image: scale 0.5, resized 64 x 48, padding 8 above and below.
  const cv::Mat image(96, 128, CV_8UC3, cv::Scalar(10, 20, 30));
  const auto dets = det.Detect(image);
  ASSERT_EQ(dets.size(), 2u);
  EXPECT_EQ(dets[0].class_id, 1);
  EXPECT_FLOAT_EQ(dets[0].confidence, 0.9f);
  EXPECT_NEAR(dets[0].box.center.x(), 64, 1e-4);
  EXPECT_NEAR(dets[0].box.center.y(), (20 - 8) * 2, 1e-4);
  EXPECT_NEAR(dets[0].box.width, 40, 1e-4);
  EXPECT_NEAR(dets[0].box.height, 20, 1e-4);
  EXPECT_NEAR(dets[0].box.angle_rad, 0.3, 1e-6);
  EXPECT_EQ(dets[1].class_id, 0);
  EXPECT_NEAR(dets[1].box.center.x(), 20, 1e-4);
  EXPECT_NEAR(dets[1].box.center.y(), 64, 1e-4);
  EXPECT_NEAR(dets[1].box.width, 24, 1e-4);
  EXPECT_NEAR(dets[1].box.height, 16, 1e-4);
  EXPECT_NEAR(dets[1].box.angle_rad, std::numbers::pi / 2, 1e-6);
  // Validation settings: one candidate per class above conf.
  DecodeOptions val;
  val.conf = 0.01f;
  val.multi_label = true;
  EXPECT_GT(det.Detect(image, val).size(), 2u);
  std::filesystem::remove_all(dir);
}

TEST(Detector, ContractErrors) {
  const auto dir = TempDir();
  const auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  };
  const int n = NumAnchors(64);
  // Three names but 7 channels (4 + 2 + 1).
  const auto mismatch = write(
      "mismatch.onnx",
      ConstantOutputModel(64, 7, std::vector<float>(7u * n, 0.0f), "{0: 'a', 1: 'b', 2: 'c'}"));
  try {
    Detector::Load(mismatch);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("class count mismatch"));
    EXPECT_THAT(e.what(), HasSubstr("3 class names"));
    EXPECT_THAT(e.what(), HasSubstr("output0 (1, 7, 84)"));
  }
  const auto anchors = write(
      "anchors.onnx",
      ConstantOutputModel(64, 7, std::vector<float>(7u * 80, 0.0f), "{0: 'a', 1: 'b'}", false, 80));
  try {
    Detector::Load(anchors);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("80 anchors, expected 84"));
    EXPECT_THAT(e.what(), HasSubstr("images (1, 3, 64, 64)"));
  }
  const auto dynamic =
      write("dynamic.onnx",
            ConstantOutputModel(64, 7, std::vector<float>(7u * n, 0.0f), "{0: 'a', 1: 'b'}", true));
  try {
    Detector::Load(dynamic);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("dynamic=False"));
    EXPECT_THAT(e.what(), HasSubstr("(1, 3, d0, d1)"));
  }
  std::filesystem::remove_all(dir);
}

TEST(OnnxMetadata, ParsesUltralyticsLiterals) {
  EXPECT_THAT(ParseNamesMetadata("{0: 'cuboid', 1: \"star\", 2: 'oct agon'}"),
              ::testing::ElementsAre("cuboid", "star", "oct agon"));
  EXPECT_THAT(ParseNamesMetadata("['a', 'b']"), ::testing::ElementsAre("a", "b"));
  EXPECT_THAT(ParseIntList("[640, 480]"), ::testing::ElementsAre(640, 480));
  EXPECT_THROW(ParseNamesMetadata("{0: 'a', 2: 'b'}"), Error);
  EXPECT_THROW(ParseNamesMetadata("{0: a}"), Error);
  EXPECT_THROW(ParseIntList("[640, x]"), Error);
}

}  // namespace
}  // namespace cad2skill::detect

namespace cad2skill::detect {
namespace {

TEST(Detector, PreprocessLetterboxesRgbOver255) {
  const std::vector<float> zeros(7u * 84u, 0.0f);
  Detector det = Detector::FromModel(OnnxModel::FromBytes(
      cad2skill::testing::ConstantOutputModel(64, 7, zeros, "{0: 'a', 1: 'b'}"), "m"));
  cv::Mat image(96, 128, CV_8UC3, cv::Scalar(0, 255, 0));      // green
  image(cv::Rect(0, 0, 64, 96)).setTo(cv::Scalar(0, 0, 255));  // left half red (BGR)
  Letterbox l;
  const cv::Mat blob = det.Preprocess(image, PreprocessMode::kPredict, &l);
  ASSERT_EQ(blob.dims, 4);
  EXPECT_EQ(l.pad_top, 8);
  EXPECT_EQ(l.pad_bottom, 8);
  EXPECT_EQ(l.resized_width, 64);
  const auto at = [&](int c, int y, int x) { return blob.ptr<float>(0, c)[y * 64 + x]; };
  EXPECT_EQ(at(0, 2, 10), 114.0f / 255.0f);  // padding, divided as Ultralytics divides
  EXPECT_FLOAT_EQ(at(0, 32, 10), 1.0f);      // R channel first
  EXPECT_FLOAT_EQ(at(2, 32, 10), 0.0f);
  EXPECT_FLOAT_EQ(at(1, 32, 50), 1.0f);  // green on the right
  // Validation mode: the long side goes to 64 first, the other to ceil(w0 r0) (32 * 1.6 = 51.2).
  const cv::Mat small(40, 32, CV_8UC3, cv::Scalar(1, 2, 3));
  det.Preprocess(small, PreprocessMode::kValidate, &l);
  EXPECT_EQ(l.resized_width, 52);
  EXPECT_EQ(l.resized_height, 64);
  // An image whose long side already is the input size is only padded; boxes map back 1:1.
  const cv::Mat exact(64, 48, CV_8UC3, cv::Scalar(1, 2, 3));
  det.Preprocess(exact, PreprocessMode::kValidate, &l);
  EXPECT_DOUBLE_EQ(l.scale, 1.0);
  EXPECT_EQ(l.pad_left, 8);
  // Every 8-bit value becomes exactly v / 255 in float (Ultralytics' `im /= 255`), not
  // v * (1 / 255), which differs in the last bit for most values.
  cv::Mat ramp(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) ramp.at<cv::Vec3b>(y, x) = cv::Vec3b::all((y * 64 + x) % 256);
  const cv::Mat rb = det.Preprocess(ramp, PreprocessMode::kPredict, &l);
  int differs_from_reciprocal = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      const int value = (y * 64 + x) % 256;
      const float got = rb.ptr<float>(0, 0)[y * 64 + x];
      EXPECT_EQ(got, static_cast<float>(value) / 255.0f) << value;
      if (got != static_cast<float>(value) * (1.0f / 255.0f)) ++differs_from_reciprocal;
    }
  }
  EXPECT_GT(differs_from_reciprocal, 0) << "the test must tell the two apart";
}

// A model whose scores are the input's red channel: detect's boxes are those of a direct
// forward of the image divided by 255 (as Ultralytics divides), near-tied scores included.
TEST(Detector, DetectEqualsAForwardOfTheInputDividedBy255) {
  constexpr int kSize = 64, kC = 7;  // 4 box + 2 classes + angle
  const int n = NumAnchors(kSize);
  std::vector<float> v(static_cast<std::size_t>(kC * n), 0.0f);
  int a = 0;
  for (int s : {8, 16, 32})
    for (int gy = 0; gy < kSize / s; ++gy)
      for (int gx = 0; gx < kSize / s; ++gx, ++a) {  // small boxes on their cells: no overlaps
        v[static_cast<std::size_t>(0 * n + a)] = s * gx + 0.5f * s;
        v[static_cast<std::size_t>(1 * n + a)] = s * gy + 0.5f * s;
        v[static_cast<std::size_t>(2 * n + a)] = 1.5f;
        v[static_cast<std::size_t>(3 * n + a)] = 1.0f;
      }
  Detector det = Detector::FromModel(OnnxModel::FromBytes(
      cad2skill::testing::ConstantOutputModel(kSize, kC, v, "{0: 'a', 1: 'b'}", "obb", false, 0,
                                              /*score_from_red=*/4),
      "m"));
  cv::Mat image(kSize, kSize, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      image.at<cv::Vec3b>(y, x)[2] = static_cast<std::uint8_t>((x * 7 + y * 13) % 256);  // red
  DecodeOptions o;
  o.conf = 0.001f;
  const auto got = det.Detect(image, o);
  cv::Mat rgb, f;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(f, CV_32FC3);
  cv::Mat blob = cv::dnn::blobFromImage(f);  // (1, 3, H, W), not scaled
  for (std::size_t i = 0; i < blob.total(); ++i) blob.ptr<float>()[i] /= 255.0f;
  const cv::Mat out = det.Forward(blob);
  Letterbox l;
  l.resized_width = l.resized_height = kSize;
  const auto want = DecodeObb(out.ptr<float>(), 2, n, l, o);
  ASSERT_EQ(got.size(), want.size());
  ASSERT_GT(got.size(), 50u);
  int differs_from_reciprocal = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].confidence, want[i].confidence) << i;
    EXPECT_EQ(got[i].box.center, want[i].box.center) << i;
    EXPECT_EQ(got[i].box.width, want[i].box.width) << i;
    const float r = std::round(got[i].confidence * 255.0f);
    EXPECT_EQ(got[i].confidence, r / 255.0f);
    differs_from_reciprocal += got[i].confidence != r * (1.0f / 255.0f);
  }
  EXPECT_GT(differs_from_reciprocal, 0) << "the test must tell the two scalings apart";
}

TEST(Detector, PlainDetectContractDecodesAxisAlignedBoxes) {
  const int n = NumAnchors(64);
  std::vector<float> v(6u * static_cast<std::size_t>(n), 0.0f);
  const auto set = [&](int a, std::array<float, 6> row) {
    for (int r = 0; r < 6; ++r)
      v[static_cast<std::size_t>(r * n + a)] = row[static_cast<std::size_t>(r)];
  };
  set(0, {20, 20, 10, 10, 0.9f, 0.0f});
  set(1, {22, 20, 10, 10, 0.8f, 0.0f});  // box IoU 0.67 < 0.7: kept by greedy NMS
  set(2, {21, 20, 10, 10, 0.7f, 0.0f});  // IoU 0.82 with the first: dropped
  set(3, {40, 40, 6, 6, 0.0f, 0.5f});
  Detector det = Detector::FromModel(OnnxModel::FromBytes(
      cad2skill::testing::ConstantOutputModel(64, 6, v, "{0: 'hand', 1: 'cup'}", "detect"), "m"));
  EXPECT_EQ(det.task(), ModelTask::kDetect);
  const auto dets = det.Detect(cv::Mat(64, 64, CV_8UC3, cv::Scalar(0, 0, 0)));
  ASSERT_EQ(dets.size(), 3u);
  EXPECT_FLOAT_EQ(dets[0].confidence, 0.9f);
  EXPECT_FLOAT_EQ(dets[1].confidence, 0.8f);
  EXPECT_EQ(dets[2].class_id, 1);
  EXPECT_EQ(dets[0].box.angle_rad, 0.0);
}

}  // namespace
}  // namespace cad2skill::detect
