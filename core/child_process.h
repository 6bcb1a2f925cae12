// Third-party code that can crash or spin on a damaged input (assimp and OpenCASCADE on a mesh
// file, libonnx's shape inference on a model) runs in a forked child, so that a crash or a
// time-out becomes an Error naming the file instead of taking the process down.
#pragma once

#include <functional>
#include <string>

namespace cad2skill {

struct ChildWork {
  std::string subject;     // the input (a file name): the start of every error
  std::string worker;      // what runs, for the errors: "the mesh importer (assimp)"
  std::string crash_hint;  // said after a crash: "the file is damaged or ..."
  std::string hang_hint;   // said after a time-out
  double timeout_s = 300;
};

// Runs `work` in a forked child and returns the bytes it returned. A child that throws gives an
// Error with the exception's message; one that dies by a signal, exits otherwise or runs past
// the time-out (then killed) gives an Error naming the subject, the worker and the signal. The
// child must not touch files: it has a copy of the process and ends with _exit (no destructors
// of the parent's state, the parent's signal handlers reset).
std::string RunInChild(const ChildWork& what, const std::function<std::string()>& work);

}  // namespace cad2skill
