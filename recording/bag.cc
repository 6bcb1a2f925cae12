#include "recording/bag.h"

#include <algorithm>
#include <cstring>

#include <bzlib.h>
#include <fmt/format.h>
#include <lz4.h>
#include <lz4frame.h>

#include "core/error.h"

namespace cad2skill::recording {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = sizeof(kMagic) - 1;
constexpr std::uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndex = 0x04, kOpChunk = 0x05,
                       kOpChunkInfo = 0x06, kOpConnection = 0x07;

std::uint32_t LoadU32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}
void StoreU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
std::string TimeField(std::uint64_t ns) {
  std::vector<std::uint8_t> b;
  StoreU32(b, static_cast<std::uint32_t>(ns / 1000000000ull));
  StoreU32(b, static_cast<std::uint32_t>(ns % 1000000000ull));
  return {b.begin(), b.end()};
}
template <typename T>
std::string Field(T v) {
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}
template <typename T>
T As(const std::map<std::string, std::string>& h, const std::string& key, const fs::path& file,
     std::uint64_t pos) {
  const auto it = h.find(key);
  if (it == h.end() || it->second.size() != sizeof(T))
    throw Error(
        fmt::format("{}: record at byte {} has no valid '{}' field", file.string(), pos, key));
  T v;
  std::memcpy(&v, it->second.data(), sizeof(T));
  return v;
}

// "name=value" fields, each prefixed by its length.
std::map<std::string, std::string> ParseFields(const std::uint8_t* p, std::size_t n,
                                               const fs::path& file, std::uint64_t pos) {
  std::map<std::string, std::string> fields;
  std::size_t i = 0;
  while (i < n) {
    if (i + 4 > n) throw Error(fmt::format("{}: corrupt header at byte {}", file.string(), pos));
    const std::uint32_t len = LoadU32(p + i);
    i += 4;
    if (len > n - i) throw Error(fmt::format("{}: corrupt header at byte {}", file.string(), pos));
    const std::string f(reinterpret_cast<const char*>(p + i), len);
    i += len;
    const auto eq = f.find('=');
    if (eq == std::string::npos)
      throw Error(fmt::format("{}: header field without '=' at byte {}", file.string(), pos));
    fields[f.substr(0, eq)] = f.substr(eq + 1);
  }
  return fields;
}
std::vector<std::uint8_t> EncodeFields(const std::vector<std::pair<std::string, std::string>>& f) {
  std::vector<std::uint8_t> out;
  for (const auto& [k, v] : f) {
    StoreU32(out, static_cast<std::uint32_t>(k.size() + 1 + v.size()));
    out.insert(out.end(), k.begin(), k.end());
    out.push_back('=');
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

struct RecordHead {
  std::map<std::string, std::string> fields;
  std::uint8_t op = 0;
  std::uint64_t data_pos = 0;
  std::uint32_t data_size = 0;
  std::uint64_t next = 0;
};

RecordHead ReadHead(std::ifstream& in, std::uint64_t pos, std::uint64_t size,
                    const fs::path& file) {
  const auto truncated = [&] {
    return Error(
        fmt::format("{}: truncated record at byte {} (file size {})", file.string(), pos, size));
  };
  if (pos + 4 > size) throw truncated();
  std::uint8_t b4[4];
  in.seekg(static_cast<std::streamoff>(pos));
  in.read(reinterpret_cast<char*>(b4), 4);
  const std::uint32_t header_len = LoadU32(b4);
  if (pos + 4 + header_len + 4 > size) throw truncated();
  std::vector<std::uint8_t> header(header_len);
  in.read(reinterpret_cast<char*>(header.data()), header_len);
  in.read(reinterpret_cast<char*>(b4), 4);
  if (!in) throw truncated();
  RecordHead r;
  r.fields = ParseFields(header.data(), header.size(), file, pos);
  const auto op = r.fields.find("op");
  if (op == r.fields.end() || op->second.size() != 1)
    throw Error(fmt::format("{}: record at byte {} has no op", file.string(), pos));
  r.op = static_cast<std::uint8_t>(op->second[0]);
  r.data_pos = pos + 4 + header_len + 4;
  r.data_size = LoadU32(b4);
  r.next = r.data_pos + r.data_size;
  if (r.next > size) throw truncated();
  return r;
}

std::vector<std::uint8_t> ReadBytes(std::ifstream& in, std::uint64_t pos, std::size_t n) {
  std::vector<std::uint8_t> out(n);
  in.seekg(static_cast<std::streamoff>(pos));
  in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n));
  return out;
}

// An LZ4 frame (roslz4 writes the standard frame format; its header checksum is not checked,
// old roslz4 versions computed it over the wrong bytes).
std::vector<std::uint8_t> Lz4Frame(const std::vector<std::uint8_t>& in, std::size_t size,
                                   const std::string& what) {
  const auto bad = [&](const char* why) {
    return Error(fmt::format("{}: lz4 chunk: {}", what, why));
  };
  if (in.size() < 7 || LoadU32(in.data()) != 0x184D2204u) throw bad("no lz4 frame magic");
  const std::uint8_t flg = in[4];
  const bool block_checksum = flg & 0x10, content_size = flg & 0x08, content_checksum = flg & 0x04,
             dict_id = flg & 0x01;
  std::size_t i = 6 + (content_size ? 8 : 0) + (dict_id ? 4 : 0) + 1;
  std::vector<std::uint8_t> out(size);
  std::size_t o = 0;
  while (true) {
    if (i + 4 > in.size()) throw bad("truncated");
    const std::uint32_t word = LoadU32(in.data() + i);
    i += 4;
    if (word == 0) break;
    const std::uint32_t n = word & 0x7FFFFFFFu;
    if (n > in.size() - i) throw bad("truncated block");
    if (word & 0x80000000u) {
      if (n > size - o) throw bad("more data than the chunk's size");
      std::memcpy(out.data() + o, in.data() + i, n);
      o += n;
    } else {
      const std::size_t dict = std::min<std::size_t>(o, 65536);
      const int got = LZ4_decompress_safe_usingDict(
          reinterpret_cast<const char*>(in.data() + i), reinterpret_cast<char*>(out.data() + o),
          static_cast<int>(n), static_cast<int>(size - o),
          reinterpret_cast<const char*>(out.data() + o - dict), static_cast<int>(dict));
      if (got < 0) throw bad("corrupt block");
      o += static_cast<std::size_t>(got);
    }
    i += n + (block_checksum ? 4 : 0);
  }
  (void)content_checksum;
  if (o != size) throw bad("decompressed size differs from the chunk's size field");
  return out;
}

}  // namespace

BagReader::BagReader(const fs::path& file) : path_(file) {
  in_.open(file, std::ios::binary);
  if (!in_) throw Error(fmt::format("{}: cannot be opened", file.string()));
  in_.seekg(0, std::ios::end);
  size_ = static_cast<std::uint64_t>(in_.tellg());
  char magic[kMagicSize] = {};
  in_.seekg(0);
  in_.read(magic, kMagicSize);
  if (!in_ || std::memcmp(magic, kMagic, kMagicSize) != 0)
    throw Error(
        fmt::format("{}: not a ROS bag (format 2.0): the file does not start with "
                    "'#ROSBAG V2.0'",
                    file.string()));
  const RecordHead header = ReadHead(in_, kMagicSize, size_, file);
  if (header.op != kOpBagHeader)
    throw Error(fmt::format("{}: the first record is not the bag header", file.string()));
  const auto index_pos = As<std::uint64_t>(header.fields, "index_pos", file, kMagicSize);
  if (index_pos == 0 || index_pos >= size_)
    throw Error(
        fmt::format("{}: the bag has no index (an interrupted recording?); "
                    "`rosbag reindex` writes one",
                    file.string()));
  std::vector<std::uint64_t> chunks;
  for (std::uint64_t pos = index_pos; pos < size_;) {
    const RecordHead r = ReadHead(in_, pos, size_, file);
    if (r.op == kOpConnection) {
      BagConnection c;
      c.id = As<std::uint32_t>(r.fields, "conn", file, pos);
      const auto topic = r.fields.find("topic");
      if (topic == r.fields.end())
        throw Error(fmt::format("{}: the connection record at byte {} has no 'topic' field",
                                file.string(), pos));
      c.topic = topic->second;
      const auto data = ReadBytes(in_, r.data_pos, r.data_size);
      const auto conn_header = ParseFields(data.data(), data.size(), file, r.data_pos);
      if (const auto t = conn_header.find("type"); t != conn_header.end()) c.type = t->second;
      connections_.push_back(c);
    } else if (r.op == kOpChunkInfo) {
      chunks.push_back(As<std::uint64_t>(r.fields, "chunk_pos", file, pos));
    }
    pos = r.next;
  }
  for (const std::uint64_t chunk : chunks) {
    const RecordHead c = ReadHead(in_, chunk, size_, file);
    if (c.op != kOpChunk)
      throw Error(fmt::format("{}: the index names a chunk at byte {} that is not one",
                              file.string(), chunk));
    for (std::uint64_t pos = c.next; pos < size_;) {
      const RecordHead r = ReadHead(in_, pos, size_, file);
      if (r.op != kOpIndex) break;
      const auto conn = As<std::uint32_t>(r.fields, "conn", file, pos);
      const auto count = As<std::uint32_t>(r.fields, "count", file, pos);
      if (std::uint64_t{count} * 12 != r.data_size)
        throw Error(fmt::format("{}: index record at byte {} holds {} bytes for {} entries",
                                file.string(), pos, r.data_size, count));
      const auto data = ReadBytes(in_, r.data_pos, r.data_size);
      auto& list = messages_[conn];
      for (std::uint32_t k = 0; k < count; ++k) {
        const std::uint8_t* e = data.data() + 12 * k;
        list.push_back({conn, std::uint64_t{LoadU32(e)} * 1000000000ull + LoadU32(e + 4), chunk,
                        LoadU32(e + 8)});
      }
      pos = r.next;
    }
  }
  for (auto& [conn, list] : messages_)
    std::stable_sort(list.begin(), list.end(),
                     [](const auto& a, const auto& b) { return a.time_ns < b.time_ns; });
}

const std::vector<BagMessageRef>& BagReader::messages(std::uint32_t connection) const {
  static const std::vector<BagMessageRef> kNone;
  const auto it = messages_.find(connection);
  return it == messages_.end() ? kNone : it->second;
}

const std::vector<std::uint8_t>& BagReader::Chunk(std::uint64_t chunk_pos) {
  if (chunk_pos == cached_chunk_) return cached_data_;
  const RecordHead c = ReadHead(in_, chunk_pos, size_, path_);
  const std::string compression = c.fields.count("compression") ? c.fields.at("compression") : "";
  const auto size = As<std::uint32_t>(c.fields, "size", path_, chunk_pos);
  std::vector<std::uint8_t> data = ReadBytes(in_, c.data_pos, c.data_size);
  const std::string what = fmt::format("{} (chunk at byte {})", path_.string(), chunk_pos);
  if (compression == "none") {
    if (data.size() != size) throw Error(what + ": size field differs from the data");
  } else if (compression == "bz2") {
    std::vector<std::uint8_t> out(size);
    unsigned int out_size = size;
    const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &out_size,
                                              reinterpret_cast<char*>(data.data()),
                                              static_cast<unsigned int>(data.size()), 0, 0);
    if (rc != BZ_OK || out_size != size)
      throw Error(fmt::format("{}: bz2 data cannot be decompressed (code {})", what, rc));
    data = std::move(out);
  } else if (compression == "lz4") {
    data = Lz4Frame(data, size, what);
  } else {
    throw Error(fmt::format("{}: unknown compression '{}' (none, bz2 and lz4 are read)", what,
                            compression));
  }
  cached_chunk_ = chunk_pos;
  cached_data_ = std::move(data);
  return cached_data_;
}

std::vector<std::uint8_t> BagReader::Read(const BagMessageRef& message) {
  const std::vector<std::uint8_t>& chunk = Chunk(message.chunk_pos);
  const auto bad = [&] {
    return Error(fmt::format("{}: message at offset {} of the chunk at byte {} is corrupt",
                             path_.string(), message.offset, message.chunk_pos));
  };
  std::size_t i = message.offset;
  if (i + 4 > chunk.size()) throw bad();
  const std::uint32_t header_len = LoadU32(chunk.data() + i);
  if (header_len > chunk.size() - i - 4 || chunk.size() - i - 4 - header_len < 4) throw bad();
  const auto fields = ParseFields(chunk.data() + i + 4, header_len, path_, message.chunk_pos);
  const auto op = fields.find("op");
  if (op == fields.end() || op->second != std::string(1, static_cast<char>(kOpMessage)))
    throw bad();
  i += 4 + header_len;
  const std::uint32_t n = LoadU32(chunk.data() + i);
  i += 4;
  if (n > chunk.size() - i) throw bad();
  return {chunk.begin() + static_cast<std::ptrdiff_t>(i),
          chunk.begin() + static_cast<std::ptrdiff_t>(i + n)};
}

// --- writer ---

namespace {
void WriteRecord(std::ofstream& out, const std::vector<std::pair<std::string, std::string>>& fields,
                 const std::vector<std::uint8_t>& data) {
  const std::vector<std::uint8_t> header = EncodeFields(fields);
  std::vector<std::uint8_t> b;
  StoreU32(b, static_cast<std::uint32_t>(header.size()));
  out.write(reinterpret_cast<const char*>(b.data()), 4);
  out.write(reinterpret_cast<const char*>(header.data()),
            static_cast<std::streamsize>(header.size()));
  b.clear();
  StoreU32(b, static_cast<std::uint32_t>(data.size()));
  out.write(reinterpret_cast<const char*>(b.data()), 4);
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size()));
}
void AppendRecord(std::vector<std::uint8_t>& out,
                  const std::vector<std::pair<std::string, std::string>>& fields,
                  const std::vector<std::uint8_t>& data) {
  const std::vector<std::uint8_t> header = EncodeFields(fields);
  StoreU32(out, static_cast<std::uint32_t>(header.size()));
  out.insert(out.end(), header.begin(), header.end());
  StoreU32(out, static_cast<std::uint32_t>(data.size()));
  out.insert(out.end(), data.begin(), data.end());
}
std::string Op(std::uint8_t op) { return std::string(1, static_cast<char>(op)); }
fs::path TempPath(const fs::path& file) { return fs::path(file.string() + ".partial"); }

void WriteBagHeader(std::ofstream& out, std::uint64_t index_pos, std::uint32_t conns,
                    std::uint32_t chunks) {
  const std::vector<std::pair<std::string, std::string>> fields = {{"op", Op(kOpBagHeader)},
                                                                   {"index_pos", Field(index_pos)},
                                                                   {"conn_count", Field(conns)},
                                                                   {"chunk_count", Field(chunks)}};
  const std::size_t header = EncodeFields(fields).size();
  // The header record is padded to 4096 bytes so that rewriting it keeps every offset.
  WriteRecord(out, fields, std::vector<std::uint8_t>(4096 - 8 - header, ' '));
}
}  // namespace

BagWriter::BagWriter(const fs::path& file, BagCompression compression, std::size_t chunk_bytes)
    : path_(file), compression_(compression), chunk_bytes_(chunk_bytes) {
  out_.open(TempPath(file), std::ios::binary | std::ios::trunc);
  if (!out_) throw Error(fmt::format("{}: cannot be written", TempPath(file).string()));
  out_.write(kMagic, kMagicSize);
  WriteBagHeader(out_, 0, 0, 0);
}

BagWriter::~BagWriter() {
  if (!closed_) {
    out_.close();
    std::error_code ec;
    fs::remove(TempPath(path_), ec);
  }
}

std::uint32_t BagWriter::AddConnection(const std::string& topic, const std::string& type) {
  const auto id = static_cast<std::uint32_t>(connections_.size());
  connections_.push_back({id, topic, type});
  return id;
}

namespace {
std::vector<std::uint8_t> ConnectionData(const BagConnection& c) {
  return EncodeFields(
      {{"topic", c.topic}, {"type", c.type}, {"md5sum", "*"}, {"message_definition", ""}});
}
}  // namespace

void BagWriter::Write(std::uint32_t connection, std::uint64_t time_ns,
                      const std::vector<std::uint8_t>& data) {
  if (connection >= connections_.size())
    throw Error(fmt::format("BagWriter: unknown connection {}", connection));
  bool seen = false;
  for (const auto& info : chunk_infos_) seen = seen || info.counts.count(connection);
  if (!seen && !chunk_index_.count(connection))  // first use: the connection record
    AppendRecord(chunk_,
                 {{"op", Op(kOpConnection)},
                  {"conn", Field(connection)},
                  {"topic", connections_[connection].topic}},
                 ConnectionData(connections_[connection]));
  chunk_index_[connection].emplace_back(time_ns, static_cast<std::uint32_t>(chunk_.size()));
  AppendRecord(chunk_,
               {{"op", Op(kOpMessage)}, {"conn", Field(connection)}, {"time", TimeField(time_ns)}},
               data);
  chunk_start_ = std::min(chunk_start_, time_ns);
  chunk_end_ = std::max(chunk_end_, time_ns);
  if (chunk_.size() >= chunk_bytes_) FlushChunk();
}

void BagWriter::FlushChunk() {
  if (chunk_index_.empty()) return;
  std::vector<std::uint8_t> data;
  std::string name;
  switch (compression_) {
    case BagCompression::kNone:
      data = chunk_;
      name = "none";
      break;
    case BagCompression::kBz2: {
      unsigned int n = static_cast<unsigned int>(chunk_.size() + chunk_.size() / 100 + 600);
      data.resize(n);
      if (BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(data.data()), &n,
                                   reinterpret_cast<char*>(chunk_.data()),
                                   static_cast<unsigned int>(chunk_.size()), 9, 0, 0) != BZ_OK)
        throw Error("BagWriter: bz2 compression failed");
      data.resize(n);
      name = "bz2";
      break;
    }
    case BagCompression::kLz4: {
      data.resize(LZ4F_compressFrameBound(chunk_.size(), nullptr));
      const std::size_t n =
          LZ4F_compressFrame(data.data(), data.size(), chunk_.data(), chunk_.size(), nullptr);
      if (LZ4F_isError(n)) throw Error("BagWriter: lz4 compression failed");
      data.resize(n);
      name = "lz4";
      break;
    }
  }
  ChunkInfo info{static_cast<std::uint64_t>(out_.tellp()), chunk_start_, chunk_end_, {}};
  WriteRecord(out_,
              {{"op", Op(kOpChunk)},
               {"compression", name},
               {"size", Field(static_cast<std::uint32_t>(chunk_.size()))}},
              data);
  for (const auto& [conn, entries] : chunk_index_) {
    std::vector<std::uint8_t> index;
    for (const auto& [t, offset] : entries) {
      StoreU32(index, static_cast<std::uint32_t>(t / 1000000000ull));
      StoreU32(index, static_cast<std::uint32_t>(t % 1000000000ull));
      StoreU32(index, offset);
    }
    WriteRecord(out_,
                {{"op", Op(kOpIndex)},
                 {"ver", Field(std::uint32_t{1})},
                 {"conn", Field(conn)},
                 {"count", Field(static_cast<std::uint32_t>(entries.size()))}},
                index);
    info.counts[conn] = static_cast<std::uint32_t>(entries.size());
  }
  chunk_infos_.push_back(std::move(info));
  chunk_.clear();
  chunk_index_.clear();
  chunk_start_ = ~std::uint64_t{0};
  chunk_end_ = 0;
}

void BagWriter::Close() {
  if (closed_) return;
  FlushChunk();
  const auto index_pos = static_cast<std::uint64_t>(out_.tellp());
  for (const auto& c : connections_)
    WriteRecord(out_, {{"op", Op(kOpConnection)}, {"conn", Field(c.id)}, {"topic", c.topic}},
                ConnectionData(c));
  for (const auto& info : chunk_infos_) {
    std::vector<std::uint8_t> counts;
    for (const auto& [conn, n] : info.counts) {
      StoreU32(counts, conn);
      StoreU32(counts, n);
    }
    WriteRecord(out_,
                {{"op", Op(kOpChunkInfo)},
                 {"ver", Field(std::uint32_t{1})},
                 {"chunk_pos", Field(info.pos)},
                 {"start_time", TimeField(info.start)},
                 {"end_time", TimeField(info.end)},
                 {"count", Field(static_cast<std::uint32_t>(info.counts.size()))}},
                counts);
  }
  out_.seekp(static_cast<std::streamoff>(kMagicSize));
  WriteBagHeader(out_, index_pos, static_cast<std::uint32_t>(connections_.size()),
                 static_cast<std::uint32_t>(chunk_infos_.size()));
  out_.close();
  if (!out_) throw Error(fmt::format("{}: write failed", TempPath(path_).string()));
  fs::rename(TempPath(path_), path_);
  closed_ = true;
}

// --- ROS serialization ---

void RosReader::Need(std::size_t n) {
  if (n > data_.size() - pos_)
    throw Error(fmt::format("{}: message ends at byte {} where {} more are needed", what_,
                            data_.size(), n));
}
std::uint8_t RosReader::U8() {
  Need(1);
  return data_[pos_++];
}
std::uint32_t RosReader::U32() {
  Need(4);
  const std::uint32_t v = LoadU32(data_.data() + pos_);
  pos_ += 4;
  return v;
}
float RosReader::F32() {
  Need(4);
  float v;
  std::memcpy(&v, data_.data() + pos_, 4);
  pos_ += 4;
  return v;
}
double RosReader::F64() {
  Need(8);
  double v;
  std::memcpy(&v, data_.data() + pos_, 8);
  pos_ += 8;
  return v;
}
std::string RosReader::String() {
  const std::uint32_t n = U32();
  Need(n);
  std::string s(reinterpret_cast<const char*>(data_.data() + pos_), n);
  pos_ += n;
  return s;
}
std::pair<std::size_t, std::size_t> RosReader::Bytes() {
  const std::uint32_t n = U32();
  Need(n);
  const std::size_t begin = pos_;
  pos_ += n;
  return {begin, n};
}

void RosWriter::U32(std::uint32_t v) { StoreU32(data, v); }
void RosWriter::F32(float v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  data.insert(data.end(), p, p + 4);
}
void RosWriter::F64(double v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  data.insert(data.end(), p, p + 8);
}
void RosWriter::String(const std::string& s) {
  U32(static_cast<std::uint32_t>(s.size()));
  data.insert(data.end(), s.begin(), s.end());
}
void RosWriter::Bytes(const std::uint8_t* p, std::size_t n) {
  U32(static_cast<std::uint32_t>(n));
  data.insert(data.end(), p, p + n);
}

}  // namespace cad2skill::recording
