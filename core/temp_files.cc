#include "core/temp_files.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cstring>
#include <string>

namespace cad2skill {

bool IsOurTemporary(const std::filesystem::path& file) {
  std::string name = file.filename().string();
  // Video writers choose the container by the extension: `NAME.tmp-PID.avi` (detect's overlays).
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".avi") == 0) {
    name = name.substr(0, name.size() - 4);
    const auto at = name.rfind(".tmp-");
    if (at == std::string::npos || at == 0 || at + 5 >= name.size()) return false;
    return std::all_of(name.begin() + static_cast<long>(at) + 5, name.end(),
                       [](unsigned char c) { return std::isdigit(c); });
  }
  const auto at = name.rfind(".tmp-");
  if (at == std::string::npos || at + 5 >= name.size()) return false;
  const std::string pid = name.substr(at + 5);
  const bool digits =
      std::all_of(pid.begin(), pid.end(), [](unsigned char c) { return std::isdigit(c); });
  if (!digits && pid != "link") return false;  // ".tmp-link": the dataset's symlink swaps
  const std::filesystem::path written = name.substr(0, at);
  static const std::array<const char*, 12> kKinds = {".png",    ".jpg", ".txt",  ".json",
                                                     ".yaml",   ".csv", ".pt",   ".onnx",
                                                     ".script", ".md",  ".html", ".mp4"};
  const std::string ext = written.extension().string();
  return !written.stem().empty() && std::find(kKinds.begin(), kKinds.end(), ext) != kKinds.end();
}

namespace {

// Fixed buffers, so that the signal handler reads no memory a writer could free: a slot's state
// is 0 free, 1 being filled or emptied, 2 holding a path.
constexpr int kSlots = 64;
constexpr std::size_t kPathBytes = 4096;
std::array<std::atomic<int>, kSlots> g_state{};
std::array<std::array<char, kPathBytes>, kSlots> g_paths{};

extern "C" void StopOnSignal(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_state[static_cast<std::size_t>(i)].load() == 2)
      ::unlink(g_paths[static_cast<std::size_t>(i)].data());
  const char* what = sig == SIGINT ? "SIGINT" : "SIGTERM";
  char message[256];
  const int n = std::snprintf(message, sizeof message,
                              "cad2skill: stopped by %s; the files being written were removed, "
                              "finished outputs are kept (run the same command again to "
                              "resume)\n",
                              what);
  if (n > 0) [[maybe_unused]]
    const auto w = ::write(2, message, static_cast<std::size_t>(n));
  ::_exit(128 + sig);
}

}  // namespace

TemporaryGuard::TemporaryGuard(const std::filesystem::path& tmp) {
  const std::string& text = tmp.native();
  if (text.size() >= kPathBytes) return;
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    if (g_state[static_cast<std::size_t>(i)].compare_exchange_strong(expected, 1)) {
      std::memcpy(g_paths[static_cast<std::size_t>(i)].data(), text.c_str(), text.size() + 1);
      g_state[static_cast<std::size_t>(i)].store(2);
      slot_ = i;
      return;
    }
  }
}

TemporaryGuard::~TemporaryGuard() {
  if (slot_ >= 0) g_state[static_cast<std::size_t>(slot_)].store(0);
}

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = StopOnSignal;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
}

}  // namespace cad2skill
