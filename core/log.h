// The one logger. Libraries log through these functions; the CLI sets the level once.
#pragma once

#include <string>
#include <string_view>

#include <fmt/format.h>

namespace cad2skill::log {

enum class Level { kDebug, kInfo, kWarn, kError, kOff };

// Parses "debug", "info", "warn", "error" or "off"; throws UsageError otherwise.
Level ParseLevel(std::string_view name);
void SetLevel(Level level);
Level GetLevel();

void Write(Level level, std::string_view message);

template <typename... Args>
void Debug(fmt::format_string<Args...> format, Args&&... args) {
  if (GetLevel() <= Level::kDebug)
    Write(Level::kDebug, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void Info(fmt::format_string<Args...> format, Args&&... args) {
  if (GetLevel() <= Level::kInfo)
    Write(Level::kInfo, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void Warn(fmt::format_string<Args...> format, Args&&... args) {
  if (GetLevel() <= Level::kWarn)
    Write(Level::kWarn, fmt::format(format, std::forward<Args>(args)...));
}
template <typename... Args>
void Error(fmt::format_string<Args...> format, Args&&... args) {
  if (GetLevel() <= Level::kError)
    Write(Level::kError, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace cad2skill::log
