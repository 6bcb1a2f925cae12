#include "core/sha256.h"

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"

namespace cad2skill {
namespace {

// FIPS 180-4 / NIST examples, and a message that crosses the padding boundary.
TEST(Sha256, KnownDigests) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, FileEqualsBytes) {
  const auto path = std::filesystem::path(::testing::TempDir()) / "sha256_test.bin";
  std::string bytes;
  for (int i = 0; i < 3'000'000; ++i) bytes += static_cast<char>(i * 7 % 251);
  std::ofstream(path, std::ios::binary) << bytes;
  EXPECT_EQ(Sha256File(path), Sha256Hex(bytes));
  EXPECT_THROW(Sha256File(path.string() + ".missing"), Error);
}

}  // namespace
}  // namespace cad2skill
