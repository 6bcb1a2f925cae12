#include "core/io.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/temp_files.h"

namespace cad2skill {

void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes) {
  std::error_code ec;
  if (path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) {
      throw Error(
          fmt::format("{}: cannot create folder: {}", path.parent_path().string(), ec.message()));
    }
  }
  const std::filesystem::path tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  const TemporaryGuard guard(tmp);  // a stop on SIGINT/SIGTERM removes it
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno)));
  // The bytes reach the disk before the rename makes them the file (a crash or a power cut
  // then leaves the old file or the new one, never a torn one).
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() &&
                       std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const int saved_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) {
    std::filesystem::remove(tmp, ec);
    throw Error(fmt::format("{}: write failed: {}", path.string(),
                            std::strerror(written ? errno : saved_errno)));
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string reason = ec.message();
    std::filesystem::remove(tmp, ec);
    throw Error(
        fmt::format("{}: cannot rename temporary file into place: {}", path.string(), reason));
  }
  // And the rename itself: the folder's entry synced (best effort; not every file system can).
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(fmt::format("{}: cannot open ({})", path.string(),
                            std::filesystem::exists(path) ? "not readable" : "no such file"));
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::string HashHex(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return fmt::format("{:016x}", h);
}

}  // namespace cad2skill
