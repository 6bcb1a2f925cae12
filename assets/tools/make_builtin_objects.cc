// Writes the built-in objects' mesh files: make_builtin_objects OUT_DIR
#include <cstdio>
#include <exception>

#include "assets/builtin_objects.h"
#include "assets/primitives.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_builtin_objects OUT_DIR\n");
    return 2;
  }
  try {
    for (const auto& o : cad2skill::assets::BuiltinObjects()) {
      cad2skill::assets::WriteObj(o.mesh_mm, std::filesystem::path(argv[1]) / o.file);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
