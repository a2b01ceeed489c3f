#pragma once
/// @file io/study_file.hpp
/// @brief The files of `cardiobo experiment` (docs/study.md, docs/file-formats.md): one file per
///        case × method (cardiobo.study-run; a checkpoint until the run finishes), and the study's
///        results.h5 (cardiobo.experiment), results.csv and summary.md. Every file is written
///        to a temporary name and renamed.

#include <string>
#include <vector>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/study/study.hpp"
#include "cardiobo/study/study_runner.hpp"

namespace cardiobo {

constexpr const char* kStudyRunSchema = "cardiobo.study-run";
constexpr const char* kExperimentSchema = "cardiobo.experiment";

/// @brief Writes @p run atomically (a checkpoint when !run.finished).
void write_study_run(const std::string& path, const StudyRun& run);
/// @brief FileError "<path>: <field>: problem" for another schema or inconsistent sizes.
StudyRun read_study_run(const std::string& path);

/// @brief The runs of a study kept as files in its folder: DIR/runs/<case>/<method>.h5 once
///        finished, DIR/runs/<case>/<method>.checkpoint.h5 until then.
class StudyRunFolder : public StudyRunStore {
 public:
  explicit StudyRunFolder(std::string folder);
  std::optional<StudyRun> finished(const std::string& case_id, const std::string& method) override;
  std::optional<StudyRun> checkpoint(const std::string& case_id, const std::string& method) override;
  void save_checkpoint(const StudyRun& run) override;
  void save_finished(const StudyRun& run) override;
  std::string where(const std::string& case_id, const std::string& method, bool checkpoint) const override;
  const std::string& folder() const { return folder_; }

 private:
  std::string folder_;
};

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

/// @brief "yes" when @p table passes issue 34's rule (miscalibrated_bin), else "no: [lo, hi):
///        fraction at P̄ mean" of the first bin that fails.
std::string reliability_verdict(const std::vector<ReliabilityBin>& table);
/// @brief The non-empty bins of @p table as "[lo, hi): nodes, fraction (P̄ mean);" each.
std::string reliability_bins(const std::vector<ReliabilityBin>& table);

/// @brief summary.md: per method mean ± sd and median of Dice, RMSE, evaluations and time; paired
///        t-tests and Wilcoxon signed-rank tests of Dice and RMSE between the study's reference
///        method and every other, over the cases both finished.
void write_study_summary(const std::string& path, const StudyConfig& study, const std::vector<StudyRun>& runs);

}  // namespace cardiobo
