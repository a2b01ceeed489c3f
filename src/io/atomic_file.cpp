#include "cardiobo/io/atomic_file.hpp"

#include <atomic>
#include <cstdio>
#include <string>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <unistd.h>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace fs = std::filesystem;

namespace {

/// "<final>.<pid>-<n>.tmp": unique to this process and output, so that two runs writing the same
/// output never share (or delete) each other's temporary; the last rename wins.
std::string temporary_name(const std::string& final_path) {
  static std::atomic<long> counter{0};
  return final_path + "." + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".tmp";
}

}  // namespace

AtomicOutput::AtomicOutput(std::string final_path)
    : final_path_(std::move(final_path)), temporary_path_(temporary_name(final_path_)) {
  if (final_path_.empty()) throw FileError("-o/--output: the output file name is empty");
  fs::path parent = fs::path(final_path_).parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    throw FileError(final_path_ + ": output folder '" + parent.string() + "' does not exist");
  }
  if (::access(parent.c_str(), W_OK) != 0) {
    throw FileError(final_path_ + ": output folder '" + parent.string() + "' is not writable");
  }
  if (fs::is_directory(final_path_, ec)) {
    throw FileError(final_path_ + ": is a folder, expected a file name");
  }
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temporary_path_, ec);
  }
}

void AtomicOutput::commit() {
  std::error_code ec;
  fs::rename(temporary_path_, final_path_, ec);
  if (ec) {
    throw FileError(final_path_ + ": cannot rename the temporary file onto it: " + ec.message());
  }
  committed_ = true;
}

void write_text_file_atomically(const std::string& path, const std::string& text) {
  AtomicOutput output(path);
  {
    std::ofstream out(output.temporary_path(), std::ios::binary | std::ios::trunc);
    if (!out) throw FileError(path + ": cannot open '" + output.temporary_path() + "' for writing");
    out << text;
    out.flush();
    if (!out) throw FileError(path + ": write failed");
  }
  output.commit();
}

}  // namespace cardiobo
