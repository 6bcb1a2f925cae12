// ROS1 bag files (format 2.0, what RealSense Viewer and `rs-record` write): the connections and
// the index are read when the file is opened, message data on demand, one chunk decompressed at a
// time (chunks may be uncompressed, bz2 or lz4). Only indexed bags are read: an interrupted
// recording without an index is reported (`rosbag reindex` repairs it). A writer with the same
// layout is here for tests and tools.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace cad2skill::recording {

struct BagConnection {
  std::uint32_t id = 0;
  std::string topic;
  std::string type;  // e.g. "sensor_msgs/Image"
};

struct BagMessageRef {
  std::uint32_t connection = 0;
  std::uint64_t time_ns = 0;    // the bag's receive time
  std::uint64_t chunk_pos = 0;  // the chunk record's offset in the file
  std::uint32_t offset = 0;     // the message record's offset in the chunk's uncompressed data
};

class BagReader {
 public:
  // Throws Error naming the file for a file that is not a bag, is truncated, unindexed, or uses
  // an unknown compression.
  explicit BagReader(const std::filesystem::path& file);

  const std::filesystem::path& path() const { return path_; }
  const std::vector<BagConnection>& connections() const { return connections_; }
  // Every message of the connection, in time order (empty for an unknown id).
  const std::vector<BagMessageRef>& messages(std::uint32_t connection) const;
  // The serialized message (ROS serialization, little-endian).
  std::vector<std::uint8_t> Read(const BagMessageRef& message);

 private:
  const std::vector<std::uint8_t>& Chunk(std::uint64_t chunk_pos);

  std::filesystem::path path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::vector<BagConnection> connections_;
  std::map<std::uint32_t, std::vector<BagMessageRef>> messages_;
  std::uint64_t cached_chunk_ = ~std::uint64_t{0};
  std::vector<std::uint8_t> cached_data_;
};

enum class BagCompression { kNone, kBz2, kLz4 };

// Writes a bag: messages are grouped into chunks of about `chunk_bytes`, each followed by its
// index records; Close writes the connections and chunk infos and the header's index position.
class BagWriter {
 public:
  BagWriter(const std::filesystem::path& file, BagCompression compression,
            std::size_t chunk_bytes = 768 * 1024);
  ~BagWriter();
  // Returns the connection id.
  std::uint32_t AddConnection(const std::string& topic, const std::string& type);
  void Write(std::uint32_t connection, std::uint64_t time_ns,
             const std::vector<std::uint8_t>& data);
  void Close();

 private:
  void FlushChunk();

  std::filesystem::path path_;
  std::ofstream out_;
  BagCompression compression_;
  std::size_t chunk_bytes_;
  std::vector<BagConnection> connections_;
  std::vector<std::uint8_t> chunk_;
  std::map<std::uint32_t, std::vector<std::pair<std::uint64_t, std::uint32_t>>> chunk_index_;
  std::uint64_t chunk_start_ = ~std::uint64_t{0}, chunk_end_ = 0;
  struct ChunkInfo {
    std::uint64_t pos, start, end;
    std::map<std::uint32_t, std::uint32_t> counts;
  };
  std::vector<ChunkInfo> chunk_infos_;
  bool closed_ = false;
};

// ROS serialization of the few message types cad2skill reads and writes.
class RosReader {
 public:
  RosReader(const std::vector<std::uint8_t>& data, std::string what)
      : data_(data), what_(std::move(what)) {}
  std::uint8_t U8();
  std::uint32_t U32();
  float F32();
  double F64();
  std::string String();
  // A uint8[] (length-prefixed); returns [begin, begin + size) in the data.
  std::pair<std::size_t, std::size_t> Bytes();
  std::size_t position() const { return pos_; }

 private:
  void Need(std::size_t n);
  const std::vector<std::uint8_t>& data_;
  std::string what_;
  std::size_t pos_ = 0;
};

class RosWriter {
 public:
  void U8(std::uint8_t v) { data.push_back(v); }
  void U32(std::uint32_t v);
  void F32(float v);
  void F64(double v);
  void String(const std::string& s);
  void Bytes(const std::uint8_t* p, std::size_t n);
  std::vector<std::uint8_t> data;
};

}  // namespace cad2skill::recording
