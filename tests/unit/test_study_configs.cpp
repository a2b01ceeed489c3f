// Every study the repository ships (configs/experiments/*.yaml) reads as a study: its keys, methods
// and cases are what the study file accepts (docs/study.md), before anyone runs it.

#include <gtest/gtest.h>

#include <filesystem>

#include "cardiobo/io/study_config.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

TEST(ShippedStudies, EveryStudyFileReadsWithCasesAndMethods) {
  long read = 0;
  for (const auto& entry : std::filesystem::directory_iterator(test::source_path("configs/experiments"))) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const StudyConfig study = read_study_config(entry.path().string());
    EXPECT_FALSE(study.hearts.empty());
    EXPECT_FALSE(study.methods.empty());
    EXPECT_TRUE(!study.cases.empty() || study.generator.per_heart > 0 || study.blobs.per_heart > 0 ||
                study.territories.per_heart > 0);
    ++read;
  }
  EXPECT_GE(read, 6);
}

}  // namespace
}  // namespace cardiobo
