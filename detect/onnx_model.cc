#include "detect/onnx_model.h"

#include <onnx/onnx_pb.h>
#include <onnx/shape_inference/implementation.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "core/child_process.h"
#include "core/error.h"
#include "core/io.h"

namespace cad2skill::detect {
namespace {

// libonnx's shape inference refused the graph (its InferenceError): patching goes on without
// the shapes it would have given.
struct InferenceStopped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string Join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

TensorInfo FromValueInfo(const onnx::ValueInfoProto& v) {
  TensorInfo t;
  t.name = v.name();
  if (!v.type().has_tensor_type() || !v.type().tensor_type().has_shape()) return t;
  for (const auto& d : v.type().tensor_type().shape().dim()) {
    if (d.has_dim_value() && d.dim_value() > 0) {
      t.shape.push_back(d.dim_value());
      t.dim_names.emplace_back();
    } else {
      t.shape.push_back(-1);
      t.dim_names.push_back(d.has_dim_param() && !d.dim_param().empty() ? d.dim_param() : "?");
    }
  }
  return t;
}

std::vector<std::int64_t> Dims(const onnx::TensorProto& t) {
  std::vector<std::int64_t> dims(static_cast<std::size_t>(t.dims_size()));
  for (int i = 0; i < t.dims_size(); ++i) dims[static_cast<std::size_t>(i)] = t.dims(i);
  return dims;
}

std::int64_t Count(const std::vector<std::int64_t>& shape) {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::vector<float> FloatValues(const onnx::TensorProto& t) {
  const auto n = static_cast<std::size_t>(Count(Dims(t)));
  std::vector<float> v(n);
  if (!t.raw_data().empty()) {
    if (t.raw_data().size() != n * sizeof(float))
      throw Error("ONNX initializer '" + t.name() + "' has " + std::to_string(t.raw_data().size()) +
                  " bytes of data for " + std::to_string(n) + " floats");
    std::memcpy(v.data(), t.raw_data().data(), n * sizeof(float));
  } else {
    if (static_cast<std::size_t>(t.float_data_size()) != n)
      throw Error("ONNX initializer '" + t.name() + "' has the wrong number of values");
    std::copy(t.float_data().begin(), t.float_data().end(), v.begin());
  }
  return v;
}

std::vector<std::int64_t> IntValues(const onnx::TensorProto& t) {
  const auto n = static_cast<std::size_t>(Count(Dims(t)));
  std::vector<std::int64_t> v(n);
  if (t.data_type() == onnx::TensorProto::INT64) {
    if (!t.raw_data().empty()) {
      if (t.raw_data().size() != n * sizeof(std::int64_t))
        throw Error("ONNX initializer '" + t.name() + "' has malformed int64 data");
      std::memcpy(v.data(), t.raw_data().data(), n * sizeof(std::int64_t));
    } else {
      std::copy(t.int64_data().begin(), t.int64_data().end(), v.begin());
    }
  } else if (t.data_type() == onnx::TensorProto::INT32) {
    if (!t.raw_data().empty()) {
      std::vector<std::int32_t> w(n);
      std::memcpy(w.data(), t.raw_data().data(), n * sizeof(std::int32_t));
      std::copy(w.begin(), w.end(), v.begin());
    } else {
      std::copy(t.int32_data().begin(), t.int32_data().end(), v.begin());
    }
  }
  return v;
}

// An integer tensor known at load time (a shape or an index computation).
struct IntTensor {
  std::vector<std::int64_t> dims;
  std::vector<std::int64_t> values;
};

std::int64_t Attr(const onnx::NodeProto& node, const std::string& name, std::int64_t fallback) {
  for (const auto& a : node.attribute())
    if (a.name() == name) return a.i();
  return fallback;
}

const onnx::AttributeProto* FindAttr(const onnx::NodeProto& node, const std::string& name) {
  for (const auto& a : node.attribute())
    if (a.name() == name) return &a;
  return nullptr;
}

// Elementwise on rank <= 1 operands (one may be a scalar or a single value).
bool Elementwise(const IntTensor& a, const IntTensor& b, const std::string& op, IntTensor& out) {
  const std::size_t n = std::max(a.values.size(), b.values.size());
  if ((a.values.size() != n && a.values.size() != 1) ||
      (b.values.size() != n && b.values.size() != 1) || a.dims.size() > 1 || b.dims.size() > 1)
    return false;
  out.dims = a.dims.size() >= b.dims.size() ? a.dims : b.dims;
  out.values.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t x = a.values[a.values.size() == 1 ? 0 : i];
    const std::int64_t y = b.values[b.values.size() == 1 ? 0 : i];
    if (op == "Add") {
      out.values[i] = x + y;
    } else if (op == "Sub") {
      out.values[i] = x - y;
    } else if (op == "Mul") {
      out.values[i] = x * y;
    } else {
      if (y == 0) return false;
      out.values[i] = x / y;
    }
  }
  return true;
}

// Evaluates one integer node whose inputs are all known; false when it is not one we fold.
bool EvalIntNode(const onnx::NodeProto& node, const std::vector<const IntTensor*>& in,
                 std::int64_t opset, IntTensor& out) {
  const std::string& op = node.op_type();
  if (op == "Identity" && in.size() == 1) {
    out = *in[0];
    return true;
  }
  if ((op == "Add" || op == "Sub" || op == "Mul" || op == "Div") && in.size() == 2)
    return Elementwise(*in[0], *in[1], op, out);
  if (op == "Cast" && in.size() == 1) {
    const auto to = Attr(node, "to", 0);
    if (to != onnx::TensorProto::INT64 && to != onnx::TensorProto::INT32) return false;
    out = *in[0];
    return true;
  }
  if (op == "Gather" && in.size() == 2) {
    if (in[0]->dims.size() != 1 || Attr(node, "axis", 0) != 0) return false;
    const auto n = static_cast<std::int64_t>(in[0]->values.size());
    out.dims = in[1]->dims;
    for (std::int64_t idx : in[1]->values) {
      if (idx < 0) idx += n;
      if (idx < 0 || idx >= n) return false;
      out.values.push_back(in[0]->values[static_cast<std::size_t>(idx)]);
    }
    return true;
  }
  if (op == "Unsqueeze" || op == "Squeeze") {
    std::vector<std::int64_t> axes;
    if (opset >= 13 && in.size() == 2) {
      axes = in[1]->values;
    } else if (const auto* a = FindAttr(node, "axes")) {
      axes.assign(a->ints().begin(), a->ints().end());
    }
    out.values = in[0]->values;
    if (op == "Unsqueeze") {
      out.dims = in[0]->dims;
      const auto rank = static_cast<std::int64_t>(out.dims.size() + axes.size());
      std::sort(axes.begin(), axes.end(),
                [&](auto x, auto y) { return (x < 0 ? x + rank : x) < (y < 0 ? y + rank : y); });
      for (auto ax : axes) {
        if (ax < 0) ax += rank;
        if (ax < 0 || ax > static_cast<std::int64_t>(out.dims.size())) return false;
        out.dims.insert(out.dims.begin() + ax, 1);
      }
    } else {
      for (auto d : in[0]->dims)
        if (d != 1) out.dims.push_back(d);
    }
    return true;
  }
  if (op == "Expand" && in.size() == 2 && in[0]->values.size() == 1 && in[1]->values.size() <= 1) {
    const std::int64_t n = in[1]->values.empty() ? 1 : in[1]->values[0];
    out.values.assign(static_cast<std::size_t>(std::max<std::int64_t>(n, 1)), in[0]->values[0]);
    out.dims = {static_cast<std::int64_t>(out.values.size())};
    return true;
  }
  if (op == "Concat") {
    for (const auto* t : in) {
      if (t->dims.size() != 1) return false;
      out.values.insert(out.values.end(), t->values.begin(), t->values.end());
    }
    out.dims = {static_cast<std::int64_t>(out.values.size())};
    return true;
  }
  if (op == "Slice" && in.size() >= 3 && in[0]->dims.size() == 1) {
    const auto n = static_cast<std::int64_t>(in[0]->values.size());
    std::int64_t start = in[1]->values.at(0), end = in[2]->values.at(0);
    const std::int64_t step = in.size() >= 5 ? in[4]->values.at(0) : 1;
    if (step != 1) return false;
    if (start < 0) start += n;
    if (end < 0) end += n;
    start = std::clamp<std::int64_t>(start, 0, n);
    end = std::clamp<std::int64_t>(end, 0, n);
    for (std::int64_t i = start; i < end; ++i)
      out.values.push_back(in[0]->values[static_cast<std::size_t>(i)]);
    out.dims = {static_cast<std::int64_t>(out.values.size())};
    return true;
  }
  return false;
}

std::vector<std::int64_t> Broadcast(std::vector<std::int64_t> a, std::vector<std::int64_t> b) {
  while (a.size() < b.size()) a.insert(a.begin(), 1);
  while (b.size() < a.size()) b.insert(b.begin(), 1);
  std::vector<std::int64_t> out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = a[i] == 1 ? b[i] : a[i];
  return out;
}

// True for a constant that OpenCV 4.6 cannot broadcast against `out`: after aligning ranks it is
// 1 on some axis where the output is not, followed by a later axis that it spans in full.
bool NeedsExpansion(std::vector<std::int64_t> c, const std::vector<std::int64_t>& out) {
  if (Count(c) <= 1) return false;
  while (c.size() < out.size()) c.insert(c.begin(), 1);
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (c[i] != 1 || out[i] == 1) continue;
    for (std::size_t j = i + 1; j < out.size(); ++j)
      if (c[j] == out[j] && out[j] > 1) return true;
  }
  return false;
}

std::vector<float> ExpandTo(const std::vector<float>& v, std::vector<std::int64_t> shape,
                            const std::vector<std::int64_t>& out) {
  while (shape.size() < out.size()) shape.insert(shape.begin(), 1);
  const auto total = static_cast<std::size_t>(Count(out));
  std::vector<float> result(total);
  std::vector<std::int64_t> index(out.size(), 0);
  for (std::size_t flat = 0; flat < total; ++flat) {
    std::int64_t src = 0;
    for (std::size_t k = 0; k < out.size(); ++k)
      src = src * shape[k] + (shape[k] == 1 ? 0 : index[k]);
    result[flat] = v[static_cast<std::size_t>(src)];
    for (std::size_t k = out.size(); k-- > 0;) {
      if (++index[k] < out[k]) break;
      index[k] = 0;
    }
  }
  return result;
}

std::string ShapeText(const std::vector<std::int64_t>& s) {
  std::vector<std::string> p;
  for (auto d : s) p.push_back(std::to_string(d));
  return "(" + Join(p, ", ") + ")";
}

}  // namespace

bool TensorInfo::IsStatic() const {
  return !shape.empty() && std::all_of(shape.begin(), shape.end(), [](auto d) { return d > 0; });
}

std::string TensorInfo::ShapeString() const {
  std::vector<std::string> p;
  for (std::size_t i = 0; i < shape.size(); ++i)
    p.push_back(shape[i] > 0 ? std::to_string(shape[i]) : dim_names[i]);
  return "(" + Join(p, ", ") + ")";
}

std::string OnnxModelInfo::Describe() const {
  std::vector<std::string> in, out;
  for (const auto& t : inputs) in.push_back(t.name + " " + t.ShapeString());
  for (const auto& t : outputs) out.push_back(t.name + " " + t.ShapeString());
  return "inputs " + Join(in, ", ") + "; outputs " + Join(out, ", ");
}

OnnxModel::OnnxModel(std::unique_ptr<onnx::ModelProto> model, std::string source)
    : model_(std::move(model)), source_(std::move(source)) {}
OnnxModel::OnnxModel(OnnxModel&&) noexcept = default;
OnnxModel& OnnxModel::operator=(OnnxModel&&) noexcept = default;
OnnxModel::~OnnxModel() = default;

OnnxModel OnnxModel::Load(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw Error("model file not found: " + path.string());
  if (std::filesystem::is_directory(path))
    throw Error("model path is a directory, expected an .onnx file: " + path.string());
  return FromBytes(ReadFile(path), path.string());
}

OnnxModel OnnxModel::FromBytes(const std::string& bytes, const std::string& source) {
  auto model = std::make_unique<onnx::ModelProto>();
  if (bytes.empty() || !model->ParseFromString(bytes) || !model->has_graph() ||
      model->graph().node_size() == 0 || model->ir_version() <= 0 ||
      model->graph().input_size() == 0 || model->graph().output_size() == 0) {
    throw Error(source +
                ": not an ONNX model (could not parse a graph with inputs, outputs and "
                "nodes from " +
                std::to_string(bytes.size()) + " bytes)");
  }
  // Every pass below reads a node's first output: a node with none (or no operator) is refused
  // here, naming it, rather than read out of bounds later.
  for (int i = 0; i < model->graph().node_size(); ++i) {
    const auto& node = model->graph().node(i);
    if (node.op_type().empty() || node.output_size() == 0 || node.output(0).empty())
      throw Error(source + ": not a valid ONNX graph: node " + std::to_string(i) + " ('" +
                  node.name() + "', op '" + node.op_type() + "') has " +
                  (node.op_type().empty() ? "no operator" : "no output"));
  }
  return OnnxModel(std::move(model), source);
}

OnnxModelInfo OnnxModel::Info() const {
  OnnxModelInfo info;
  std::unordered_set<std::string> initializers;
  for (const auto& t : model_->graph().initializer()) initializers.insert(t.name());
  for (const auto& v : model_->graph().input())
    if (!initializers.count(v.name())) info.inputs.push_back(FromValueInfo(v));
  for (const auto& v : model_->graph().output()) info.outputs.push_back(FromValueInfo(v));
  for (const auto& p : model_->metadata_props()) info.metadata[p.key()] = p.value();
  for (const auto& o : model_->opset_import())
    if (o.domain().empty() || o.domain() == "ai.onnx") info.opset = o.version();
  return info;
}

std::string OnnxModel::Serialize() const {
  std::string bytes;
  if (!model_->SerializeToString(&bytes)) throw Error(source_ + ": could not serialise the model");
  return bytes;
}

namespace {

using Shapes = std::unordered_map<std::string, std::vector<std::int64_t>>;
using Names = std::unordered_set<std::string>;

// Constant nodes become initializers, so every later pass sees constants in one place.
int ConstantsToInitializers(onnx::GraphProto& graph, const Names& graph_outputs) {
  int n = 0;
  auto* nodes = graph.mutable_node();
  for (int i = 0; i < nodes->size();) {
    const auto& node = nodes->Get(i);
    const auto* value = node.op_type() == "Constant" ? FindAttr(node, "value") : nullptr;
    if (value && value->has_t() && !graph_outputs.count(node.output(0))) {
      auto* t = graph.add_initializer();
      *t = value->t();
      t->set_name(node.output(0));
      nodes->DeleteSubrange(i, 1);
      ++n;
    } else {
      ++i;
    }
  }
  return n;
}

// Identity nodes: consumers read the Identity's input directly.
int RemoveIdentities(onnx::GraphProto& graph, const Names& graph_outputs) {
  const auto rename_uses = [&](const std::string& from, const std::string& to) {
    for (auto& node : *graph.mutable_node())
      for (auto& in : *node.mutable_input())
        if (in == from) in = to;
  };
  int n = 0;
  auto* nodes = graph.mutable_node();
  for (int i = 0; i < nodes->size();) {
    const auto node = nodes->Get(i);
    if (node.op_type() == "Identity" && node.input_size() == 1 &&
        !graph_outputs.count(node.output(0))) {
      nodes->DeleteSubrange(i, 1);
      rename_uses(node.output(0), node.input(0));
      ++n;
    } else {
      ++i;
    }
  }
  return n;
}

// Shapes of every value, from ONNX shape inference on the static input shapes. libonnx's
// inference divides by a model's strides and indexes by its axes unchecked (a zero stride is a
// SIGFPE): it runs in a child, whose crash is an error naming the file, and whose own refusal
// (an InferenceError) is InferenceStopped.
Shapes InferShapes(const onnx::ModelProto& model, const std::string& source) {
  ChildWork what;
  what.subject = source;
  what.worker = "ONNX shape inference (libonnx)";
  what.crash_hint = "the model is damaged or not a valid ONNX graph";
  what.hang_hint = "a damaged model can make it loop";
  what.timeout_s = 300;
  const std::string answer = RunInChild(what, [&] {
    onnx::ModelProto m = model;
    try {
      onnx::shape_inference::InferShapes(m);
    } catch (const std::exception& e) {
      return std::string("E") + e.what();
    }
    return "M" + m.SerializeAsString();
  });
  if (answer.empty() || answer[0] != 'M')
    throw InferenceStopped(answer.empty() ? std::string() : answer.substr(1));
  onnx::ModelProto inferred;
  if (!inferred.ParseFromArray(answer.data() + 1, static_cast<int>(answer.size() - 1)))
    throw Error(source + ": ONNX shape inference (libonnx) sent an unreadable model");
  Shapes shapes;
  const auto add = [&](const onnx::ValueInfoProto& v) {
    const TensorInfo t = FromValueInfo(v);
    if (t.IsStatic() || (t.shape.empty() && v.type().tensor_type().has_shape()))
      shapes[t.name] = t.shape;
  };
  for (const auto& v : inferred.graph().input()) add(v);
  for (const auto& v : inferred.graph().value_info()) add(v);
  for (const auto& v : inferred.graph().output()) add(v);
  for (const auto& t : inferred.graph().initializer()) shapes[t.name()] = Dims(t);
  return shapes;
}

// One round of folding: every Shape node of a known shape and every integer node whose inputs
// are all known constants becomes an INT64 initializer. Returns whether anything was folded.
bool FoldIntegerNodesOnce(onnx::GraphProto& graph, std::int64_t opset, const Names& graph_outputs,
                          Shapes& shapes, std::map<std::string, int>& folded_ops) {
  std::unordered_map<std::string, IntTensor> known;
  for (const auto& t : graph.initializer())
    if (t.data_type() == onnx::TensorProto::INT64 || t.data_type() == onnx::TensorProto::INT32)
      known[t.name()] = {Dims(t), IntValues(t)};
  bool progress = false;
  std::vector<std::string> new_constants;
  auto* nodes = graph.mutable_node();
  for (int i = 0; i < nodes->size();) {
    const auto& node = nodes->Get(i);
    IntTensor value;
    bool folded = false;
    if (node.op_type() == "Shape" && node.input_size() == 1 && node.output_size() == 1) {
      const auto it = shapes.find(node.input(0));
      if (it != shapes.end() && !it->second.empty()) {
        value.dims = {static_cast<std::int64_t>(it->second.size())};
        value.values = it->second;
        folded = true;
      }
    } else if (node.output_size() == 1 && node.input_size() > 0) {
      std::vector<const IntTensor*> in;
      bool all = true;
      for (const auto& name : node.input()) {
        const auto it = name.empty() ? known.end() : known.find(name);
        if (it == known.end()) {
          all = false;
          break;
        }
        in.push_back(&it->second);
      }
      folded = all && EvalIntNode(node, in, opset, value);
    }
    if (folded && !graph_outputs.count(node.output(0))) {
      ++folded_ops[node.op_type()];
      known[node.output(0)] = value;
      new_constants.push_back(node.output(0));
      nodes->DeleteSubrange(i, 1);
      progress = true;
    } else {
      ++i;
    }
  }
  for (const auto& name : new_constants) {
    const IntTensor& v = known[name];
    auto* t = graph.add_initializer();
    t->set_name(name);
    t->set_data_type(onnx::TensorProto::INT64);
    for (auto d : v.dims) t->add_dims(d);
    t->set_raw_data(v.values.data(), v.values.size() * sizeof(std::int64_t));
    shapes[name] = v.dims;
  }
  return progress;
}

// Constants that broadcast over a leading or middle axis, expanded to the full shape. Returns
// how many, with up to three examples.
int ExpandBroadcastConstants(onnx::GraphProto& graph, Shapes& shapes,
                             std::vector<std::string>& examples) {
  std::unordered_map<std::string, int> init_index;
  for (int i = 0; i < graph.initializer_size(); ++i) init_index[graph.initializer(i).name()] = i;
  int n = 0;
  for (auto& node : *graph.mutable_node()) {
    const std::string& op = node.op_type();
    if ((op != "Mul" && op != "Add" && op != "Sub" && op != "Div") || node.input_size() != 2)
      continue;
    for (int k = 0; k < 2; ++k) {
      const auto it = init_index.find(node.input(k));
      const auto other = shapes.find(node.input(1 - k));
      if (it == init_index.end() || other == shapes.end() || init_index.count(node.input(1 - k)))
        continue;
      const auto& t = graph.initializer(it->second);
      if (t.data_type() != onnx::TensorProto::FLOAT) continue;
      const auto cshape = Dims(t);
      const auto out = Broadcast(cshape, other->second);
      if (!NeedsExpansion(cshape, out)) continue;
      const std::string name = node.input(k) + "_expanded_" + std::to_string(n);
      auto* e = graph.add_initializer();
      e->set_name(name);
      e->set_data_type(onnx::TensorProto::FLOAT);
      for (auto d : out) e->add_dims(d);
      const auto values = ExpandTo(FloatValues(t), cshape, out);
      e->set_raw_data(values.data(), values.size() * sizeof(float));
      if (examples.size() < 3)
        examples.push_back(op + " '" + node.name() + "' " + ShapeText(cshape) + " -> " +
                           ShapeText(out));
      node.set_input(k, name);
      shapes[name] = out;
      init_index[name] = graph.initializer_size() - 1;
      ++n;
    }
  }
  return n;
}

Names UsedValues(const onnx::GraphProto& graph, const Names& graph_outputs) {
  Names used(graph_outputs.begin(), graph_outputs.end());
  for (const auto& node : graph.node())
    for (const auto& in : node.input()) used.insert(in);
  return used;
}

// Dead nodes and unused initializers go, and initializers listed as graph inputs (old
// exporters) that are gone. Returns the number of nodes removed.
int RemoveDeadNodes(onnx::GraphProto& graph, const Names& graph_outputs) {
  int removed_nodes = 0;
  for (bool changed = true; changed;) {
    changed = false;
    const Names used = UsedValues(graph, graph_outputs);
    auto* nodes = graph.mutable_node();
    for (int i = nodes->size(); i-- > 0;) {
      const auto& node = nodes->Get(i);
      const bool any = std::any_of(node.output().begin(), node.output().end(),
                                   [&](const std::string& o) { return used.count(o) > 0; });
      if (!any) {
        nodes->DeleteSubrange(i, 1);
        ++removed_nodes;
        changed = true;
      }
    }
  }
  const Names used = UsedValues(graph, graph_outputs);
  auto* inits = graph.mutable_initializer();
  for (int i = inits->size(); i-- > 0;)
    if (!used.count(inits->Get(i).name())) inits->DeleteSubrange(i, 1);
  auto* inputs = graph.mutable_input();
  Names init_names;
  for (const auto& t : graph.initializer()) init_names.insert(t.name());
  for (int i = inputs->size(); i-- > 0;)
    if (!used.count(inputs->Get(i).name()) && !init_names.count(inputs->Get(i).name()))
      inputs->DeleteSubrange(i, 1);
  return removed_nodes;
}

}  // namespace

std::vector<std::string> OnnxModel::PatchForOpenCv() {
  auto& graph = *model_->mutable_graph();
  const std::int64_t opset = Info().opset;
  std::vector<std::string> log;
  Names graph_outputs;
  for (const auto& o : graph.output()) graph_outputs.insert(o.name());

  if (const int n = ConstantsToInitializers(graph, graph_outputs))
    log.push_back("turned " + std::to_string(n) + " Constant node(s) into initializers");
  if (const int n = RemoveIdentities(graph, graph_outputs))
    log.push_back("removed " + std::to_string(n) + " Identity node(s)");

  // Integer shape computations folded into constants (static Slice bounds). A folded slice gives
  // shape inference the sizes downstream, so inference and folding alternate until done.
  Shapes shapes;
  std::map<std::string, int> folded_ops;
  bool inference_failed = false;
  for (bool progress = true; progress;) {
    shapes.clear();
    try {
      shapes = InferShapes(*model_, source_);
    } catch (const InferenceStopped& e) {
      if (!inference_failed) log.push_back(std::string("shape inference stopped: ") + e.what());
      inference_failed = true;
    }
    progress = FoldIntegerNodesOnce(graph, opset, graph_outputs, shapes, folded_ops);
  }
  if (!folded_ops.empty()) {
    std::vector<std::string> parts;
    int total = 0;
    for (const auto& [op, count] : folded_ops) {
      parts.push_back(op + " x" + std::to_string(count));
      total += count;
    }
    log.push_back("folded " + std::to_string(total) + " integer shape node(s) into constants (" +
                  Join(parts, ", ") + "), making their slices static");
  }

  std::vector<std::string> examples;
  if (const int n = ExpandBroadcastConstants(graph, shapes, examples))
    log.push_back("expanded " + std::to_string(n) + " broadcast constant(s) to full shape (" +
                  Join(examples, "; ") + ")");
  if (const int n = RemoveDeadNodes(graph, graph_outputs))
    log.push_back("removed " + std::to_string(n) + " dead node(s)");
  graph.clear_value_info();
  return log;
}

std::vector<std::string> ParseNamesMetadata(const std::string& text) {
  // {0: 'a', 1: "b"} or ['a', 'b']
  std::vector<std::pair<int, std::string>> items;
  std::size_t i = 0;
  const auto fail = [&](const std::string& why) -> void {
    throw Error("cannot read class names '" + text + "': " + why);
  };
  const auto skip = [&] {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  };
  const auto quoted = [&]() -> std::string {
    skip();
    if (i >= text.size() || (text[i] != '\'' && text[i] != '"')) fail("expected a quoted name");
    const char q = text[i++];
    std::string s;
    while (i < text.size() && text[i] != q) {
      if (text[i] == '\\' && i + 1 < text.size()) ++i;
      s += text[i++];
    }
    if (i >= text.size()) fail("unterminated name");
    ++i;
    return s;
  };
  skip();
  if (i >= text.size()) fail("empty");
  const char open = text[i];
  if (open != '{' && open != '[') fail("expected { or [");
  const char close = open == '{' ? '}' : ']';
  ++i;
  int next = 0;
  while (true) {
    skip();
    if (i < text.size() && text[i] == close) break;
    int key = next;
    if (open == '{') {
      std::size_t used = 0;
      try {
        key = std::stoi(text.substr(i), &used);
      } catch (const std::exception&) {
        fail("expected an integer key");
      }
      i += used;
      skip();
      if (i >= text.size() || text[i] != ':') fail("expected ':'");
      ++i;
    }
    items.emplace_back(key, quoted());
    ++next;
    skip();
    if (i < text.size() && text[i] == ',') {
      ++i;
      continue;
    }
    skip();
    if (i >= text.size() || text[i] != close) fail("expected ',' or closing bracket");
    break;
  }
  std::sort(items.begin(), items.end());
  std::vector<std::string> names;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (items[k].first != static_cast<int>(k)) fail("class ids are not 0..n-1");
    names.push_back(items[k].second);
  }
  return names;
}

std::vector<int> ParseIntList(const std::string& text) {
  std::vector<int> out;
  std::string cleaned;
  for (char c : text)
    cleaned += (c == '[' || c == ']' || c == '(' || c == ')' || c == ',') ? ' ' : c;
  std::istringstream in(cleaned);
  std::string tok;
  while (in >> tok) {
    try {
      std::size_t used = 0;
      out.push_back(std::stoi(tok, &used));
      if (used != tok.size()) throw std::invalid_argument(tok);
    } catch (const std::exception&) {
      throw Error("cannot read integer list '" + text + "'");
    }
  }
  return out;
}

}  // namespace cad2skill::detect
