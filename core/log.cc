#include "core/log.h"

#include <atomic>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "core/error.h"

namespace cad2skill::log {
namespace {

std::atomic<Level> g_level{Level::kInfo};

spdlog::logger& Logger() {
  // Logs go to stderr so that stdout stays free for results a user may pipe.
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto l = spdlog::stderr_color_mt("cad2skill");
    l->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    l->set_level(spdlog::level::trace);
    return l;
  }();
  return *logger;
}

}  // namespace

Level ParseLevel(std::string_view name) {
  if (name == "debug") return Level::kDebug;
  if (name == "info") return Level::kInfo;
  if (name == "warn") return Level::kWarn;
  if (name == "error") return Level::kError;
  if (name == "off") return Level::kOff;
  throw UsageError("unknown log level '" + std::string(name) +
                   "' (valid: debug, info, warn, error, off)");
}

void SetLevel(Level level) { g_level = level; }
Level GetLevel() { return g_level; }

void Write(Level level, std::string_view message) {
  switch (level) {
    case Level::kDebug:
      Logger().debug(message);
      break;
    case Level::kInfo:
      Logger().info(message);
      break;
    case Level::kWarn:
      Logger().warn(message);
      break;
    case Level::kError:
      Logger().error(message);
      break;
    case Level::kOff:
      break;
  }
}

}  // namespace cad2skill::log
