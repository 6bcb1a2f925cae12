#include "core/temp_files.h"

#include <gtest/gtest.h>

namespace cad2skill {
namespace {

TEST(TempFiles, OnlyTheAtomicWritersPatternIsOurs) {
  for (const char* ours : {"000001.png.tmp-4242", "labels/000001.txt.tmp-7", "data.yaml.tmp-1",
                           "/run/weights/best.pt.tmp-99", "manifest.json.tmp-123",
                           "images/a.png.tmp-link", "overlays/clip.tmp-321.avi"})
    EXPECT_TRUE(IsOurTemporary(ours)) << ours;
  for (const char* theirs :
       {"report.tmp-2024-draft.txt", "notes.txt.tmp-", "notes.txt.tmp-12a", "photo.tmp-12",
        "thesis.docx.tmp-5", ".tmp-5", "000001.png", "a.png.tmp-linked", "holiday.avi",
        "holiday.tmp-2024.b.avi", ".tmp-5.avi", "clip.tmp-.avi"})
    EXPECT_FALSE(IsOurTemporary(theirs)) << theirs;
}

}  // namespace
}  // namespace cad2skill
