#include "assets/import_guard.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "core/child_process.h"
#include "core/error.h"

namespace cad2skill::assets {
namespace {

// Buffered sequential reads of a file, for walking a PLY body without loading it whole.
class Reader {
 public:
  Reader(std::ifstream& in, std::uint64_t offset) : in_(in), buf_(1 << 20) {
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
  }
  // The next byte, or -1 at the end of the file.
  int Get() {
    if (pos_ == len_ && !Fill()) return -1;
    return static_cast<unsigned char>(buf_[pos_++]);
  }
  // Skips `n` bytes; false when the file ends first.
  bool Skip(std::uint64_t n) {
    while (n > 0) {
      if (pos_ == len_ && !Fill()) return false;
      const std::uint64_t take = std::min<std::uint64_t>(n, len_ - pos_);
      pos_ += static_cast<std::size_t>(take);
      n -= take;
    }
    return true;
  }
  // Reads `n` (at most 8) bytes into `out`; false when the file ends first.
  bool Read(unsigned char* out, int n) {
    for (int i = 0; i < n; ++i) {
      const int c = Get();
      if (c < 0) return false;
      out[i] = static_cast<unsigned char>(c);
    }
    return true;
  }

 private:
  bool Fill() {
    in_.read(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    len_ = static_cast<std::size_t>(in_.gcount());
    pos_ = 0;
    return len_ > 0;
  }
  std::ifstream& in_;
  std::vector<char> buf_;
  std::size_t pos_ = 0, len_ = 0;
};

// Bytes of a PLY scalar type, or 0 for an unknown name.
int PlyTypeBytes(std::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

bool PlyTypeIsInteger(std::string_view t) {
  return t != "float" && t != "float32" && t != "double" && t != "float64";
}

struct PlyProperty {
  std::string name;
  int bytes = 0;        // the scalar's, or the list items'
  int count_bytes = 0;  // > 0 for a list: bytes of its count
  bool count_signed = false;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

// The list count of a binary row as an unsigned number (a negative count is an error).
bool ListCount(const unsigned char* b, const PlyProperty& p, bool big_endian, std::uint64_t* n) {
  std::uint64_t v = 0;
  for (int i = 0; i < p.count_bytes; ++i) {
    const int k = big_endian ? i : p.count_bytes - 1 - i;
    v = (v << 8) | b[k];
  }
  if (p.count_signed && (v >> (8 * p.count_bytes - 1)) != 0) return false;
  *n = v;
  return true;
}

template <typename T>
void AppendVector(std::string* out, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  out->append(reinterpret_cast<const char*>(&n), sizeof n);
  if (n > 0) out->append(reinterpret_cast<const char*>(v.data()), n * sizeof(T));
}

// Reads a vector written by AppendVector from `bytes` at `*at`.
template <typename T>
bool ReadVector(const std::string& bytes, std::size_t* at, std::vector<T>* v) {
  std::uint64_t n = 0;
  if (bytes.size() - *at < sizeof n) return false;
  std::memcpy(&n, bytes.data() + *at, sizeof n);
  *at += sizeof n;
  if (n > (bytes.size() - *at) / sizeof(T)) return false;
  v->resize(static_cast<std::size_t>(n));
  // An empty vector's data() may be null, which memcpy must not get even for 0 bytes.
  if (n > 0) std::memcpy(static_cast<void*>(v->data()), bytes.data() + *at, n * sizeof(T));
  *at += n * sizeof(T);
  return true;
}

// Strings and plain values in the same framing as AppendVector.
void AppendString(std::string* out, const std::string& s) {
  AppendVector(out, std::vector<char>(s.begin(), s.end()));
}

bool ReadString(const std::string& bytes, std::size_t* at, std::string* s) {
  std::vector<char> v;
  if (!ReadVector(bytes, at, &v)) return false;
  s->assign(v.begin(), v.end());
  return true;
}

template <typename T>
void AppendValue(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof value);
}

template <typename T>
bool ReadValue(const std::string& bytes, std::size_t* at, T* value) {
  if (bytes.size() - *at < sizeof(T)) return false;
  std::memcpy(value, bytes.data() + *at, sizeof(T));
  *at += sizeof(T);
  return true;
}

void AppendMaterials(std::string* out, const std::vector<MaterialInfo>& materials) {
  AppendValue<std::uint64_t>(out, materials.size());
  for (const MaterialInfo& m : materials) {
    AppendString(out, m.name);
    AppendVector(out, std::vector<double>(m.base_color.begin(), m.base_color.end()));
    AppendVector(out, std::vector<double>{m.metallic.value_or(NAN), m.roughness.value_or(NAN),
                                          m.emissive[0], m.emissive[1], m.emissive[2], m.opacity});
    AppendValue<std::uint64_t>(out, m.triangles);
    AppendValue<std::uint64_t>(out, m.textures.size());
    for (const TextureRef& t : m.textures) {
      AppendString(out, t.kind);
      AppendString(out, t.path);
      AppendValue<std::uint8_t>(out, static_cast<std::uint8_t>(t.embedded | (t.found << 1)));
      AppendVector(out, t.embedded_data);
      AppendValue<std::int32_t>(out, t.embedded_width);
      AppendValue<std::int32_t>(out, t.embedded_height);
    }
    AppendValue<std::uint8_t>(out, m.importer_default ? 1 : 0);
    AppendString(out, m.alpha_mode);
    AppendValue<double>(out, m.alpha_cutoff);
  }
}

bool ReadMaterials(const std::string& bytes, std::size_t* at, std::vector<MaterialInfo>* out) {
  std::uint64_t n = 0;
  if (!ReadValue(bytes, at, &n) || n > bytes.size()) return false;
  for (std::uint64_t i = 0; i < n; ++i) {
    MaterialInfo m;
    std::vector<double> base, values;
    std::uint64_t triangles = 0, textures = 0;
    if (!ReadString(bytes, at, &m.name) || !ReadVector(bytes, at, &base) || base.size() != 4 ||
        !ReadVector(bytes, at, &values) || values.size() != 6 ||
        !ReadValue(bytes, at, &triangles) || !ReadValue(bytes, at, &textures) ||
        textures > bytes.size())
      return false;
    std::copy(base.begin(), base.end(), m.base_color.begin());
    if (!std::isnan(values[0])) m.metallic = values[0];
    if (!std::isnan(values[1])) m.roughness = values[1];
    m.emissive = {values[2], values[3], values[4]};
    m.opacity = values[5];
    m.triangles = static_cast<std::size_t>(triangles);
    for (std::uint64_t k = 0; k < textures; ++k) {
      TextureRef t;
      std::uint8_t flags = 0;
      std::int32_t width = 0, height = 0;
      if (!ReadString(bytes, at, &t.kind) || !ReadString(bytes, at, &t.path) ||
          !ReadValue(bytes, at, &flags) || !ReadVector(bytes, at, &t.embedded_data) ||
          !ReadValue(bytes, at, &width) || !ReadValue(bytes, at, &height) || width < 0 ||
          height < 0)
        return false;
      t.embedded = flags & 1;
      t.found = (flags & 2) != 0;
      t.embedded_width = width;
      t.embedded_height = height;
      m.textures.push_back(std::move(t));
    }
    std::uint8_t importer_default = 0;
    if (!ReadValue(bytes, at, &importer_default) || !ReadString(bytes, at, &m.alpha_mode) ||
        !ReadValue(bytes, at, &m.alpha_cutoff))
      return false;
    m.importer_default = importer_default != 0;
    out->push_back(std::move(m));
  }
  return true;
}

// A PLY header: its elements, format and the byte where the body starts.
struct PlyHeader {
  std::vector<PlyElement> elements;
  std::string format;
  std::size_t body_start = 0;
  int lines = 0;
};

PlyHeader ReadPlyHeader(std::ifstream& in, const std::string& f) {
  constexpr std::size_t kMaxHeader = 64 * 1024;
  std::string head(kMaxHeader, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));

  PlyHeader h;
  std::vector<PlyElement>& elements = h.elements;
  std::string& format = h.format;
  std::size_t pos = 0;
  int line_no = 0;
  bool ended = false;
  while (pos < head.size()) {
    const std::size_t nl = head.find('\n', pos);
    if (nl == std::string::npos) break;
    std::string_view line(head.data() + pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl + 1;
    ++line_no;
    const auto w = Words(line);
    auto fail = [&](const std::string& what) {
      return Error(fmt::format("{}:{}: PLY header: {} ('{}')", f, line_no, what, line));
    };
    if (line_no == 1) {
      if (line != "ply") throw Error(fmt::format("{}: not a PLY file (no 'ply' on line 1)", f));
      continue;
    }
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "format") {
      if (w.size() != 3 ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian"))
        throw fail("format must be ascii, binary_little_endian or binary_big_endian");
      format = std::string(w[1]);
    } else if (w[0] == "element") {
      PlyElement e;
      if (w.size() != 3) throw fail("an element needs a name and a count");
      const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size())
        throw fail(fmt::format("element count '{}' is not a whole number", w[2]));
      e.name = std::string(w[1]);
      elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (elements.empty()) throw fail("a property before any element");
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        p.count_bytes = PlyTypeBytes(w[2]);
        p.bytes = PlyTypeBytes(w[3]);
        if (p.count_bytes == 0 || !PlyTypeIsInteger(w[2]) || p.bytes == 0)
          throw fail("unknown or non-integer list count type");
        p.count_signed = w[2][0] != 'u';
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        p.bytes = PlyTypeBytes(w[1]);
        if (p.bytes == 0) throw fail(fmt::format("unknown property type '{}'", w[1]));
        p.name = std::string(w[2]);
      } else {
        throw fail("a property is 'property TYPE NAME' or 'property list COUNT ITEM NAME'");
      }
      elements.back().properties.push_back(std::move(p));
    } else if (w[0] == "end_header" && w.size() == 1) {
      ended = true;
      break;
    } else {
      throw fail("unknown header line");
    }
  }
  if (!ended) {
    throw Error(fmt::format("{}: PLY header has no 'end_header' line{} (a damaged or cut file)", f,
                            head.size() == kMaxHeader
                                ? fmt::format(" within its first {} KiB", kMaxHeader / 1024)
                                : ""));
  }
  if (format.empty()) throw Error(fmt::format("{}: PLY header has no 'format' line", f));
  if (elements.empty()) throw Error(fmt::format("{}: PLY header declares no elements", f));
  for (const auto& e : elements) {
    if (e.count > 0 && e.properties.empty())
      throw Error(
          fmt::format("{}: PLY element '{}' has {} rows but no properties", f, e.name, e.count));
  }
  h.body_start = pos;
  h.lines = line_no;
  return h;
}

Error CutPly(const std::string& f, const PlyElement& e, std::uint64_t row) {
  return Error(fmt::format(
      "{}: PLY file ends inside element '{}' row {} of {} (the header declares more data than "
      "the file holds: a cut or damaged file)",
      f, e.name, row + 1, e.count));
}

// An ASCII body, one token at a time; a list's first token says how many follow.
void CheckAsciiPlyBody(Reader& body, const PlyHeader& h, const std::string& f) {
  const auto cut = [&](const PlyElement& e, std::uint64_t row) { return CutPly(f, e, row); };
  const auto& elements = h.elements;
  const int line_no = h.lines;
  // One token at a time; a list's first token says how many follow.
  std::uint64_t line = static_cast<std::uint64_t>(line_no) + 1;
  std::string token;
  std::uint64_t token_line = line;
  auto next = [&]() {
    token.clear();
    int c = body.Get();
    while (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      if (c == '\n') ++line;
      c = body.Get();
    }
    token_line = line;
    while (c >= 0 && c != ' ' && c != '\t' && c != '\r' && c != '\n') {
      token.push_back(static_cast<char>(c));
      if (token.size() > 64) break;
      c = body.Get();
    }
    if (c == '\n') ++line;
    return !token.empty();
  };
  for (const auto& e : elements) {
    for (std::uint64_t row = 0; row < e.count; ++row) {
      for (const auto& p : e.properties) {
        std::uint64_t items = 1;
        if (p.count_bytes > 0) {
          if (!next()) throw cut(e, row);
          const auto r = std::from_chars(token.data(), token.data() + token.size(), items);
          if (r.ec != std::errc() || r.ptr != token.data() + token.size())
            throw Error(
                fmt::format("{}:{}: PLY list count '{}' of element '{}' row {} is not "
                            "a whole number",
                            f, token_line, token, e.name, row + 1));
        }
        for (std::uint64_t k = 0; k < items; ++k) {
          if (!next()) throw cut(e, row);
          char* end = nullptr;
          std::strtod(token.c_str(), &end);
          if (end != token.c_str() + token.size())
            throw Error(
                fmt::format("{}:{}: PLY value '{}' of element '{}' row {} is not a "
                            "number",
                            f, token_line, token, e.name, row + 1));
        }
      }
    }
  }
}

// A binary body: fixed-size elements skipped at once, lists row by row.
void CheckBinaryPlyBody(Reader& body, const PlyHeader& h, const std::string& f) {
  const auto cut = [&](const PlyElement& e, std::uint64_t row) { return CutPly(f, e, row); };
  const auto& elements = h.elements;
  const bool big_endian = h.format == "binary_big_endian";
  for (const auto& e : elements) {
    bool fixed = true;
    std::uint64_t row_bytes = 0;
    for (const auto& p : e.properties) {
      fixed = fixed && p.count_bytes == 0;
      row_bytes += static_cast<std::uint64_t>(p.bytes);
    }
    if (fixed) {
      if (e.count > 0 && (row_bytes > UINT64_MAX / e.count || !body.Skip(e.count * row_bytes))) {
        throw Error(fmt::format(
            "{}: PLY body is shorter than its header declares: element '{}' needs {} rows of {} "
            "bytes (a cut or damaged file)",
            f, e.name, e.count, row_bytes));
      }
      continue;
    }
    for (std::uint64_t row = 0; row < e.count; ++row) {
      for (const auto& p : e.properties) {
        if (p.count_bytes == 0) {
          if (!body.Skip(static_cast<std::uint64_t>(p.bytes))) throw cut(e, row);
          continue;
        }
        unsigned char b[8];
        std::uint64_t items = 0;
        if (!body.Read(b, p.count_bytes)) throw cut(e, row);
        if (!ListCount(b, p, big_endian, &items))
          throw Error(
              fmt::format("{}: PLY element '{}' row {}: negative list count", f, e.name, row + 1));
        if (!body.Skip(items * static_cast<std::uint64_t>(p.bytes))) throw cut(e, row);
      }
    }
  }
}

}  // namespace

void CheckPlyHeader(const std::filesystem::path& file) {
  const std::string f = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open", f));
  const PlyHeader h = ReadPlyHeader(in, f);
  // The body: walk every declared row, so that a cut file is found here and not in the parser.
  Reader body(in, h.body_start);
  if (h.format == "ascii") {
    CheckAsciiPlyBody(body, h, f);
  } else {
    CheckBinaryPlyBody(body, h, f);
  }
}

ImportResult ImportInChild(const std::filesystem::path& file, const std::string& importer,
                           double timeout_s, const std::function<ImportResult()>& import) {
  ChildWork what;
  what.subject = file.string();
  what.worker = fmt::format("the mesh importer ({})", importer);
  what.crash_hint = "the file is damaged or uses a variant it cannot read";
  what.hang_hint = "a damaged file can make it loop; convert or repair the file";
  what.timeout_s = timeout_s;
  const std::string bytes = RunInChild(what, [&] {
    const ImportResult r = import();
    std::string out;
    AppendValue<std::uint64_t>(&out, r.source_meshes);
    AppendVector(&out, r.mesh.positions);
    AppendVector(&out, r.mesh.normals);
    AppendVector(&out, r.mesh.uvs);
    AppendVector(&out, r.mesh.triangles);
    AppendVector(&out, r.mesh.triangle_materials);
    AppendMaterials(&out, r.materials);
    return out;
  });
  ImportResult r;
  std::uint64_t meshes = 0;
  std::size_t at = 0;
  const bool ok = ReadValue(bytes, &at, &meshes) && ReadVector(bytes, &at, &r.mesh.positions) &&
                  ReadVector(bytes, &at, &r.mesh.normals) && ReadVector(bytes, &at, &r.mesh.uvs) &&
                  ReadVector(bytes, &at, &r.mesh.triangles) &&
                  ReadVector(bytes, &at, &r.mesh.triangle_materials) &&
                  ReadMaterials(bytes, &at, &r.materials);
  if (!ok) throw Error(fmt::format("{}: {} sent a short result", what.subject, what.worker));
  const bool materials_fit =
      r.mesh.triangle_materials.empty() ||
      (r.mesh.triangle_materials.size() == r.mesh.triangles.size() &&
       std::all_of(r.mesh.triangle_materials.begin(), r.mesh.triangle_materials.end(),
                   [&](std::uint32_t m) { return m < r.materials.size(); }));
  if (!materials_fit)
    throw Error(fmt::format("{}: {} sent triangle materials that do not match its {} material(s)",
                            what.subject, what.worker, r.materials.size()));
  r.source_meshes = static_cast<std::size_t>(meshes);
  return r;
}

}  // namespace cad2skill::assets
