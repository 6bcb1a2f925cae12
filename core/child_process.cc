#include "core/child_process.h"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <exception>

#include <fmt/format.h>

#include "core/error.h"

namespace cad2skill {
namespace {

std::string SignalName(int sig) {
  const char* name = sigabbrev_np(sig);
  return name ? fmt::format("SIG{}", name) : fmt::format("signal {}", sig);
}

bool WriteAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

// The child's answer: one status byte (0: result, 1: an exception's message), then the bytes.
[[noreturn]] void Answer(int fd, std::uint8_t status, const std::string& bytes) {
  const bool ok = WriteAll(fd, &status, 1) && WriteAll(fd, bytes.data(), bytes.size());
  ::_exit(ok ? 0 : 3);
}

}  // namespace

std::string RunInChild(const ChildWork& what, const std::function<std::string()>& work) {
  int fds[2];
  if (::pipe(fds) != 0)
    throw Error(
        fmt::format("{}: cannot start {}: {}", what.subject, what.worker, std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(
        fmt::format("{}: cannot start {}: {}", what.subject, what.worker, std::strerror(errno)));
  }
  if (pid == 0) {
    // The parent's stop handlers would remove the parent's temporaries, and a sanitizer's or
    // fuzzer's crash handlers would report the parent's input: a signal simply ends the child,
    // and the parent tells which.
    for (const int sig : {SIGINT, SIGTERM, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT})
      ::signal(sig, SIG_DFL);
    ::close(fds[0]);
    try {
      Answer(fds[1], 0, work());
    } catch (const std::exception& e) {
      Answer(fds[1], 1, e.what());
    } catch (...) {
      ::_exit(4);
    }
  }
  ::close(fds[1]);
  std::string bytes;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(what.timeout_s);
  bool timed_out = false;
  char buf[1 << 16];
  for (;;) {
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min(left * 1000.0, 1000.0)) + 1);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    throw Error(fmt::format("{}: {} did not finish within {} s and was stopped ({})", what.subject,
                            what.worker, what.timeout_s, what.hang_hint));
  if (WIFSIGNALED(wstatus))
    throw Error(fmt::format("{}: {} crashed on this file ({}); {}", what.subject, what.worker,
                            SignalName(WTERMSIG(wstatus)), what.crash_hint));
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0 || bytes.empty())
    throw Error(fmt::format("{}: {} failed (exit status {})", what.subject, what.worker,
                            WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1));
  const bool threw = bytes[0] == 1;
  bytes.erase(0, 1);  // the status byte; the result can be megabytes: not copied
  if (threw) throw Error(bytes);
  return bytes;
}

}  // namespace cad2skill
