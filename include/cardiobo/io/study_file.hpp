#pragma once
/// @file io/study_file.hpp
/// @brief The files of `cardiobo experiment` (docs/study.md, docs/file-formats.md): one file per
///        case × method (cardiobo.study-run; a checkpoint until the run finishes), and the study's
///        results.h5 (cardiobo.experiment), results.csv and summary.md. Every file is written
///        to a temporary name and renamed.

#include <string>
#include <vector>

#include "cardiobo/geometry.hpp"
#include "cardiobo/study.hpp"

namespace cardiobo {

constexpr const char* kStudyRunSchema = "cardiobo.study-run";
constexpr const char* kExperimentSchema = "cardiobo.experiment";

/// @brief Writes @p run atomically (a checkpoint when !run.finished).
void write_study_run(const std::string& path, const StudyRun& run);
/// @brief FileError "<path>: <field>: problem" for another schema or inconsistent sizes.
StudyRun read_study_run(const std::string& path);

/// @brief One heart of the results: its name and geometry (nodes and segments, for the figures).
struct StudyHeartGeometry {
  std::string name;
  const Heart* heart = nullptr;
};

/// @brief results.h5: the hearts' nodes and segments, every case's truth, every run's estimate,
///        trace, metrics and (FH) the tree's progress.
void write_study_results(const std::string& path, const StudyConfig& study,
                         const std::vector<StudyHeartGeometry>& hearts, const std::vector<StudyRun>& runs);

/// @brief results.csv: one row per case × method.
void write_study_csv(const std::string& path, const std::vector<StudyRun>& runs);

/// @brief summary.md: per method mean ± sd and median of Dice, RMSE, evaluations and time; paired
///        t-tests and Wilcoxon signed-rank tests of Dice and RMSE between the study's reference
///        method and every other, over the cases both finished.
void write_study_summary(const std::string& path, const StudyConfig& study, const std::vector<StudyRun>& runs);

}  // namespace cardiobo
