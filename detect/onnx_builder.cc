#include "detect/onnx_builder.h"

#include <onnx/onnx_pb.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"

namespace cad2skill::detect {
namespace {

void SetShape(onnx::ValueInfoProto* info, const std::vector<std::int64_t>& shape) {
  auto* tensor = info->mutable_type()->mutable_tensor_type();
  tensor->set_elem_type(onnx::TensorProto::FLOAT);
  auto* s = tensor->mutable_shape();
  int symbol = 0;
  for (std::int64_t d : shape) {
    auto* dim = s->add_dim();
    if (d < 0) {
      dim->set_dim_param("d" + std::to_string(symbol++));
    } else {
      dim->set_dim_value(d);
    }
  }
}

void SetAttribute(onnx::AttributeProto* a, const std::string& name, const OnnxAttribute& value) {
  a->set_name(name);
  if (const auto* i = std::get_if<std::int64_t>(&value)) {
    a->set_type(onnx::AttributeProto::INT);
    a->set_i(*i);
  } else if (const auto* f = std::get_if<float>(&value)) {
    a->set_type(onnx::AttributeProto::FLOAT);
    a->set_f(*f);
  } else if (const auto* s = std::get_if<std::string>(&value)) {
    a->set_type(onnx::AttributeProto::STRING);
    a->set_s(*s);
  } else if (const auto* is = std::get_if<std::vector<std::int64_t>>(&value)) {
    a->set_type(onnx::AttributeProto::INTS);
    for (auto v : *is) a->add_ints(v);
  } else if (const auto* fs = std::get_if<std::vector<float>>(&value)) {
    a->set_type(onnx::AttributeProto::FLOATS);
    for (auto v : *fs) a->add_floats(v);
  }
}

}  // namespace

OnnxGraphBuilder::OnnxGraphBuilder(std::string graph_name, int opset)
    : model_(std::make_unique<onnx::ModelProto>()) {
  model_->set_ir_version(7);
  model_->set_producer_name("cad2skill");
  auto* op = model_->add_opset_import();
  op->set_domain("");
  op->set_version(opset);
  model_->mutable_graph()->set_name(std::move(graph_name));
}

OnnxGraphBuilder::~OnnxGraphBuilder() = default;

void OnnxGraphBuilder::Input(const std::string& name, const std::vector<std::int64_t>& shape) {
  auto* in = model_->mutable_graph()->add_input();
  in->set_name(name);
  SetShape(in, shape);
}

void OnnxGraphBuilder::Output(const std::string& name, const std::vector<std::int64_t>& shape) {
  auto* out = model_->mutable_graph()->add_output();
  out->set_name(name);
  SetShape(out, shape);
}

std::string OnnxGraphBuilder::Initializer(const std::string& name,
                                          const std::vector<std::int64_t>& shape,
                                          const std::vector<float>& values) {
  auto* t = model_->mutable_graph()->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (auto d : shape) t->add_dims(d);
  t->set_raw_data(values.data(), values.size() * sizeof(float));
  return name;
}

std::string OnnxGraphBuilder::InitializerInt64(const std::string& name,
                                               const std::vector<std::int64_t>& shape,
                                               const std::vector<std::int64_t>& values) {
  auto* t = model_->mutable_graph()->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::INT64);
  for (auto d : shape) t->add_dims(d);
  t->set_raw_data(values.data(), values.size() * sizeof(std::int64_t));
  return name;
}

std::string OnnxGraphBuilder::UniqueName(const std::string& prefix) {
  return prefix + "_" + std::to_string(counter_++);
}

std::string OnnxGraphBuilder::Node(const std::string& op, const std::vector<std::string>& inputs,
                                   const std::map<std::string, OnnxAttribute>& attributes,
                                   std::vector<std::string> outputs) {
  if (outputs.empty()) outputs.push_back(UniqueName(op));
  auto* node = model_->mutable_graph()->add_node();
  node->set_op_type(op);
  node->set_name(UniqueName(op + "_node"));
  for (const auto& in : inputs) node->add_input(in);
  for (const auto& out : outputs) node->add_output(out);
  for (const auto& [name, value] : attributes) SetAttribute(node->add_attribute(), name, value);
  return outputs.front();
}

std::vector<std::string> OnnxGraphBuilder::NodeOutputs(
    const std::string& op, const std::vector<std::string>& inputs, int num_outputs,
    const std::map<std::string, OnnxAttribute>& attributes) {
  std::vector<std::string> outputs;
  for (int i = 0; i < num_outputs; ++i) outputs.push_back(UniqueName(op));
  Node(op, inputs, attributes, outputs);
  return outputs;
}

void OnnxGraphBuilder::Metadata(const std::string& key, const std::string& value) {
  auto* p = model_->add_metadata_props();
  p->set_key(key);
  p->set_value(value);
}

std::string OnnxGraphBuilder::Serialize() const {
  std::string bytes;
  if (!model_->SerializeToString(&bytes)) throw Error("could not serialise the ONNX graph");
  return bytes;
}

int NumAnchors(int image_size) {
  int n = 0;
  for (int s : {8, 16, 32}) n += (image_size / s) * (image_size / s);
  return n;
}

namespace {

// Writes the network layer by layer; each helper returns its output tensor name.
class YoloWriter {
 public:
  YoloWriter(const YoloGraphSpec& spec, OnnxGraphBuilder& b)
      : spec_(spec), b_(b), rng_(spec.seed) {}

  int Channels(int c) const {
    const double scaled = std::min(c, spec_.max_channels) * spec_.width;
    return static_cast<int>(std::ceil(scaled / 8.0) * 8);
  }
  int Depth(int n) const {
    return n > 1 ? std::max(static_cast<int>(std::lround(n * spec_.depth)), 1) : n;
  }

  // Names of the weight and bias initializers of the next convolution.
  std::pair<std::string, std::string> Params(std::int64_t c2, std::int64_t c1, std::int64_t k,
                                             float bias_fill) {
    std::vector<float> w, bias;
    if (!spec_.weights.empty()) {
      if (next_weight_ >= spec_.weights.size())
        throw Error("YOLO graph: more convolutions than the " +
                    std::to_string(spec_.weights.size()) + " weights given");
      const ConvWeights& cw = spec_.weights[next_weight_++];
      const std::vector<std::int64_t> expected = {c2, c1, k, k};
      if (cw.shape != expected || cw.bias.size() != static_cast<std::size_t>(c2) ||
          cw.weight.size() != static_cast<std::size_t>(c2 * c1 * k * k))
        throw Error("YOLO graph: weights " + std::to_string(next_weight_ - 1) +
                    " do not have the shape (" + std::to_string(c2) + ", " + std::to_string(c1) +
                    ", " + std::to_string(k) + ", " + std::to_string(k) + ")");
      w = cw.weight;
      bias = cw.bias;
    } else {
      w.resize(static_cast<std::size_t>(c2 * c1 * k * k));
      const double sd = std::sqrt(2.0 / static_cast<double>(c1 * k * k)) * 0.5;
      for (auto& v : w) v = static_cast<float>(rng_.Normal() * sd);
      bias.resize(static_cast<std::size_t>(c2));
      for (auto& v : bias)
        v = std::isnan(bias_fill) ? static_cast<float>(rng_.Normal() * 0.05) : bias_fill;
    }
    std::string wname = b_.Initializer(b_.UniqueName("w"), {c2, c1, k, k}, w);
    // torch emits Identity for initializers it shares between two uses.
    if (spec_.identity_weights) wname = b_.Node("Identity", {wname});
    return {wname, b_.Initializer(b_.UniqueName("b"), {c2}, bias)};
  }
  void CheckAllWeightsUsed() const {
    if (!spec_.weights.empty() && next_weight_ != spec_.weights.size())
      throw Error("YOLO graph: " + std::to_string(spec_.weights.size()) + " weights given, " +
                  std::to_string(next_weight_) + " convolutions written");
  }

  std::string Conv2d(const std::string& x, int c1, int c2, int k, int s,
                     float bias = std::nanf("")) {
    const std::int64_t p = k / 2;
    const auto [w, b] = Params(c2, c1, k, bias);
    return b_.Node("Conv", {x, w, b},
                   {{"kernel_shape", std::vector<std::int64_t>{k, k}},
                    {"strides", std::vector<std::int64_t>{s, s}},
                    {"pads", std::vector<std::int64_t>{p, p, p, p}},
                    {"dilations", std::vector<std::int64_t>{1, 1}},
                    {"group", std::int64_t{1}}});
  }
  // Conv + folded BN + SiLU (exported as Sigmoid then Mul).
  std::string Conv(const std::string& x, int c1, int c2, int k, int s) {
    const std::string y = Conv2d(x, c1, c2, k, s);
    return b_.Node("Mul", {y, b_.Node("Sigmoid", {y})});
  }

  std::pair<std::string, std::string> Halves(const std::string& x, int c, int spatial) {
    if (!spec_.chunk_as_slices) {
      auto outs = b_.NodeOutputs(
          "Split", {x}, 2, {{"axis", std::int64_t{1}}, {"split", std::vector<std::int64_t>{c, c}}});
      return {outs[0], outs[1]};
    }
    (void)spatial;
    // chunk(2, 1) as torch 1.13's opset-11 symbolic writes it for a dynamic size.
    const std::string dim_size = b_.Node(
        "Gather", {b_.Node("Shape", {x}), b_.InitializerInt64(b_.UniqueName("i"), {1}, {1})},
        {{"axis", std::int64_t{0}}});
    const std::string chunks = b_.InitializerInt64(b_.UniqueName("chunks"), {1}, {2});
    const std::string minus1 =
        b_.Node("Sub", {chunks, b_.InitializerInt64(b_.UniqueName("one"), {1}, {1})});
    const std::string size = b_.Node("Div", {b_.Node("Add", {dim_size, minus1}), chunks});
    const std::string rest = b_.Node("Sub", {dim_size, b_.Node("Mul", {size, minus1})});
    const std::string splits =
        b_.Node("Concat", {b_.Node("Expand", {size, minus1}), rest}, {{"axis", std::int64_t{0}}});
    const std::string axes = b_.InitializerInt64(b_.UniqueName("axes"), {1}, {1});
    std::string start = b_.InitializerInt64(b_.UniqueName("zero"), {1}, {0});
    std::vector<std::string> parts;
    for (int i = 0; i < 2; ++i) {
      const std::string len =
          b_.Node("Gather", {splits, b_.InitializerInt64(b_.UniqueName("i"), {1}, {i})},
                  {{"axis", std::int64_t{0}}});
      const std::string end = b_.Node("Add", {start, len});
      parts.push_back(b_.Node("Slice", {x, start, end, axes}));
      start = end;
    }
    return {parts[0], parts[1]};
  }

  std::string C2f(const std::string& x, int c1, int c2, int n, bool shortcut, int spatial) {
    const int c = c2 / 2;
    const std::string y = Conv(x, c1, 2 * c, 1, 1);
    auto [a, last] = Halves(y, c, spatial);
    std::vector<std::string> parts = {a, last};
    for (int i = 0; i < n; ++i) {
      std::string m = Conv(Conv(last, c, c, 3, 1), c, c, 3, 1);
      if (shortcut) m = b_.Node("Add", {last, m});
      parts.push_back(m);
      last = m;
    }
    const std::string cat = b_.Node("Concat", parts, {{"axis", std::int64_t{1}}});
    return Conv(cat, (2 + n) * c, c2, 1, 1);
  }

  std::string Sppf(const std::string& x, int c1, int c2) {
    const int c = c1 / 2;
    const std::string y = Conv(x, c1, c, 1, 1);
    std::vector<std::string> parts = {y};
    for (int i = 0; i < 3; ++i) {
      parts.push_back(b_.Node("MaxPool", {parts.back()},
                              {{"kernel_shape", std::vector<std::int64_t>{5, 5}},
                               {"strides", std::vector<std::int64_t>{1, 1}},
                               {"pads", std::vector<std::int64_t>{2, 2, 2, 2}},
                               {"ceil_mode", std::int64_t{0}},
                               {"dilations", std::vector<std::int64_t>{1, 1}}}));
    }
    return Conv(b_.Node("Concat", parts, {{"axis", std::int64_t{1}}}), 4 * c, c2, 1, 1);
  }

  std::string Upsample(const std::string& x) {
    const std::string roi = b_.Initializer(b_.UniqueName("roi"), {0}, {});
    const std::string scales = b_.Initializer(b_.UniqueName("scales"), {4}, {1, 1, 2, 2});
    return b_.Node("Resize", {x, roi, scales},
                   {{"mode", std::string("nearest")},
                    {"coordinate_transformation_mode", std::string("asymmetric")},
                    {"nearest_mode", std::string("floor")}});
  }

  std::string Reshape(const std::string& x, const std::vector<std::int64_t>& shape) {
    const std::string s = b_.InitializerInt64(b_.UniqueName("shape"),
                                              {static_cast<std::int64_t>(shape.size())}, shape);
    return b_.Node("Reshape", {x, s});
  }

  std::string Build() {
    const int S = spec_.image_size;
    b_.Input("images", {1, 3, S, S});
    const int c16 = Channels(64), c32 = Channels(128), c64 = Channels(256), c128 = Channels(512),
              c256 = Channels(1024);
    std::string x = Conv("images", 3, c16, 3, 2);
    x = Conv(x, c16, c32, 3, 2);
    x = C2f(x, c32, c32, Depth(3), true, S / 4);
    x = Conv(x, c32, c64, 3, 2);
    const std::string p3 = C2f(x, c64, c64, Depth(6), true, S / 8);
    x = Conv(p3, c64, c128, 3, 2);
    const std::string p4 = C2f(x, c128, c128, Depth(6), true, S / 16);
    x = Conv(p4, c128, c256, 3, 2);
    x = C2f(x, c256, c256, Depth(3), true, S / 32);
    const std::string p5 = Sppf(x, c256, c256);
    // PAN neck.
    x = b_.Node("Concat", {Upsample(p5), p4}, {{"axis", std::int64_t{1}}});
    const std::string h12 = C2f(x, c256 + c128, c128, Depth(3), false, S / 16);
    x = b_.Node("Concat", {Upsample(h12), p3}, {{"axis", std::int64_t{1}}});
    const std::string o3 = C2f(x, c128 + c64, c64, Depth(3), false, S / 8);
    x = b_.Node("Concat", {Conv(o3, c64, c64, 3, 2), h12}, {{"axis", std::int64_t{1}}});
    const std::string o4 = C2f(x, c64 + c128, c128, Depth(3), false, S / 16);
    x = b_.Node("Concat", {Conv(o4, c128, c128, 3, 2), p5}, {{"axis", std::int64_t{1}}});
    const std::string o5 = C2f(x, c128 + c256, c256, Depth(3), false, S / 32);
    return Head({o3, o4, o5}, {c64, c128, c256});
  }

  std::string Head(const std::vector<std::string>& feats, const std::vector<int>& ch) {
    const int nc = spec_.num_classes, reg_max = 16, S = spec_.image_size;
    const int c2 = std::max({16, ch[0] / 4, reg_max * 4});
    const int c3 = std::max(ch[0], std::min(nc, 100));
    const int c4 = std::max(ch[0] / 4, 1);
    const std::int64_t n = NumAnchors(S);
    std::vector<std::string> levels, angles;
    const int strides[3] = {8, 16, 32};
    for (int i = 0; i < 3; ++i) {
      const std::int64_t hw = static_cast<std::int64_t>(S / strides[i]) * (S / strides[i]);
      const std::string box =
          Conv2d(Conv(Conv(feats[i], ch[i], c2, 3, 1), c2, c2, 3, 1), c2, 4 * reg_max, 1, 1, 1.0f);
      const float cls_bias =
          static_cast<float>(std::log(5.0 / nc / std::pow(640.0 / strides[i], 2)));
      const std::string cls =
          Conv2d(Conv(Conv(feats[i], ch[i], c3, 3, 1), c3, c3, 3, 1), c3, nc, 1, 1, cls_bias);
      levels.push_back(Reshape(b_.Node("Concat", {box, cls}, {{"axis", std::int64_t{1}}}),
                               {1, 4 * reg_max + nc, hw}));
      if (spec_.obb) {
        const std::string ang =
            Conv2d(Conv(Conv(feats[i], ch[i], c4, 3, 1), c4, c4, 3, 1), c4, 1, 1, 1);
        angles.push_back(Reshape(ang, {1, 1, hw}));
      }
    }
    const std::string all = b_.Node("Concat", levels, {{"axis", std::int64_t{2}}});
    auto split = b_.NodeOutputs(
        "Split", {all}, 2,
        {{"axis", std::int64_t{1}}, {"split", std::vector<std::int64_t>{4 * reg_max, nc}}});
    // DFL: softmax over the 16 bins, expectation by a 1x1 convolution with weights 0..15.
    std::string d = Reshape(split[0], {1, 4, reg_max, n});
    d = b_.Node("Transpose", {d}, {{"perm", std::vector<std::int64_t>{0, 2, 1, 3}}});
    d = b_.Node("Softmax", {d}, {{"axis", std::int64_t{1}}});
    std::vector<float> bins(reg_max);
    for (int i = 0; i < reg_max; ++i) bins[static_cast<std::size_t>(i)] = static_cast<float>(i);
    d = b_.Node("Conv", {d, b_.Initializer(b_.UniqueName("dfl"), {1, reg_max, 1, 1}, bins)},
                {{"kernel_shape", std::vector<std::int64_t>{1, 1}}});
    const std::string dist = Reshape(d, {1, 4, n});
    // Anchor centres (grid + 0.5) and strides.
    std::vector<float> anchors(static_cast<std::size_t>(2 * n)),
        stride_row(static_cast<std::size_t>(n));
    std::size_t k = 0;
    for (int s : strides) {
      const int g = S / s;
      for (int yy = 0; yy < g; ++yy) {
        for (int xx = 0; xx < g; ++xx, ++k) {
          anchors[k] = static_cast<float>(xx + 0.5);
          anchors[static_cast<std::size_t>(n) + k] = static_cast<float>(yy + 0.5);
          stride_row[k] = static_cast<float>(s);
        }
      }
    }
    const std::string anchor = b_.Initializer(b_.UniqueName("anchors"), {1, 2, n}, anchors);
    std::string decoded;
    auto lr =
        b_.NodeOutputs("Split", {dist}, 2,
                       {{"axis", std::int64_t{1}}, {"split", std::vector<std::int64_t>{2, 2}}});
    const std::string wh = b_.Node("Add", {lr[0], lr[1]});
    std::string angle;
    if (spec_.obb) {
      const std::string raw = b_.Node("Concat", angles, {{"axis", std::int64_t{2}}});
      const std::string sig = b_.Node("Sigmoid", {raw});
      const std::string q = b_.Initializer(b_.UniqueName("quarter"), {}, {0.25f});
      const std::string pi =
          b_.Initializer(b_.UniqueName("pi"), {}, {static_cast<float>(std::numbers::pi)});
      angle = b_.Node("Mul", {b_.Node("Sub", {sig, q}), pi});
      // dist2rbox: rotate the centre offset (rb - lt) / 2 by the angle.
      const std::string half = b_.Initializer(b_.UniqueName("half"), {}, {2.0f});
      const std::string off = b_.Node("Div", {b_.Node("Sub", {lr[1], lr[0]}), half});
      auto xy =
          b_.NodeOutputs("Split", {off}, 2,
                         {{"axis", std::int64_t{1}}, {"split", std::vector<std::int64_t>{1, 1}}});
      const std::string cs = b_.Node("Cos", {angle}), sn = b_.Node("Sin", {angle});
      const std::string xr =
          b_.Node("Sub", {b_.Node("Mul", {xy[0], cs}), b_.Node("Mul", {xy[1], sn})});
      const std::string yr =
          b_.Node("Add", {b_.Node("Mul", {xy[0], sn}), b_.Node("Mul", {xy[1], cs})});
      const std::string centre =
          b_.Node("Add", {b_.Node("Concat", {xr, yr}, {{"axis", std::int64_t{1}}}), anchor});
      decoded = b_.Node("Concat", {centre, wh}, {{"axis", std::int64_t{1}}});
    } else {
      const std::string half = b_.Initializer(b_.UniqueName("half"), {}, {2.0f});
      const std::string off = b_.Node("Div", {b_.Node("Sub", {lr[1], lr[0]}), half});
      decoded = b_.Node("Concat", {b_.Node("Add", {off, anchor}), wh}, {{"axis", std::int64_t{1}}});
    }
    std::string scaled;
    if (spec_.stride_as_row) {
      scaled =
          b_.Node("Mul", {decoded, b_.Initializer(b_.UniqueName("strides"), {1, n}, stride_row)});
    } else {
      std::vector<float> full(static_cast<std::size_t>(4 * n));
      for (std::size_t r = 0; r < 4; ++r)
        std::copy(stride_row.begin(), stride_row.end(), full.begin() + static_cast<long>(r * n));
      scaled = b_.Node("Mul", {decoded, b_.Initializer(b_.UniqueName("strides"), {1, 4, n}, full)});
    }
    std::vector<std::string> rows = {scaled, b_.Node("Sigmoid", {split[1]})};
    if (spec_.obb) rows.push_back(angle);
    const std::int64_t channels = 4 + nc + (spec_.obb ? 1 : 0);
    b_.Node("Concat", rows, {{"axis", std::int64_t{1}}}, {"output0"});
    b_.Output("output0", {1, channels, n});
    return "output0";
  }

 private:
  const YoloGraphSpec& spec_;
  OnnxGraphBuilder& b_;
  Rng rng_;
  std::size_t next_weight_ = 0;
};

}  // namespace

std::string BuildYoloGraph(const YoloGraphSpec& spec) {
  if (spec.image_size <= 0 || spec.image_size % 32 != 0)
    throw UsageError("YOLO image size must be a positive multiple of 32, got " +
                     std::to_string(spec.image_size));
  if (spec.num_classes < 1) throw UsageError("YOLO graph needs at least one class");
  OnnxGraphBuilder b("yolov8", 12);
  YoloWriter writer(spec, b);
  writer.Build();
  writer.CheckAllWeightsUsed();
  std::string names = "{";
  for (int i = 0; i < spec.num_classes; ++i) {
    const std::string name = i < static_cast<int>(spec.names.size())
                                 ? spec.names[static_cast<std::size_t>(i)]
                                 : "class" + std::to_string(i);
    names += (i ? ", " : "") + std::to_string(i) + ": '" + name + "'";
  }
  names += "}";
  b.Metadata("names", names);
  b.Metadata("imgsz",
             "[" + std::to_string(spec.image_size) + ", " + std::to_string(spec.image_size) + "]");
  b.Metadata("stride", "32");
  b.Metadata("task", spec.obb ? "obb" : "detect");
  b.Metadata("description", "cad2skill YOLOv8 graph");
  return b.Serialize();
}

}  // namespace cad2skill::detect
