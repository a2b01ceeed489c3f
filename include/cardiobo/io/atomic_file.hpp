#pragma once
/// @file io/atomic_file.hpp
/// @brief Write-to-temporary-then-rename, so that a crash or an error never leaves a truncated
///        result behind and never damages a file that was already there.

#include <string>

namespace cardiobo {

/// @brief Owns "<path>.<pid>-<n>.tmp" while an output is being written (a name of its own, so
///        that two runs writing the same output do not collide: the last rename wins). commit()
///        renames it onto <path>; destruction without commit() removes the temporary and leaves
///        <path> untouched.
class AtomicOutput {
 public:
  /// @brief Checks that the folder of @p final_path exists and is writable (FileError otherwise).
  explicit AtomicOutput(std::string final_path);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  /// @brief Where to write: "<final_path>.<pid>-<n>.tmp".
  const std::string& temporary_path() const { return temporary_path_; }
  /// @brief The name the output gets on commit().
  const std::string& final_path() const { return final_path_; }
  /// @brief Renames the temporary onto the final path (atomic within one file system).
  void commit();

 private:
  std::string final_path_;
  std::string temporary_path_;
  bool committed_ = false;
};

/// @brief Writes @p text to @p path atomically (used for XDMF, CSV and other text outputs).
void write_text_file_atomically(const std::string& path, const std::string& text);

}  // namespace cardiobo
