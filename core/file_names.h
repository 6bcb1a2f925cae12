// Names that users give (objects, classes) as file names. A class named '../../x' or 'a/b' must
// not write outside --out, and one named 'con' or '.hidden' should still give a plain file: every
// name that becomes part of a path goes through FileNameFor, and the names of one run through
// CheckFileNames, so that two names never share a file.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace cad2skill {

// `name` as one path component: ASCII letters, digits, '_', '-' and '.' kept, every other byte
// (a path separator, a space, a control character, a byte of a non-ASCII character) as '_'; a
// leading '.' as '_' (no hidden files, no '.' or '..'); empty as '_'; at most 100 bytes.
std::string FileNameFor(std::string_view name);

// Throws Error naming both when two of `names` (the `what` of a run: "class names", ...) give the
// same FileNameFor, e.g. 'a/b' and 'a_b'.
void CheckFileNames(const std::vector<std::string>& names, std::string_view what);

}  // namespace cad2skill
