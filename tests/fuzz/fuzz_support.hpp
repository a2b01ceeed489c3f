#pragma once
// Shared by the fuzz targets: the readers take paths, so each input is written to a temporary file
// of this process (one per extension, created once and rewritten for every input).

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo::fuzz {

/// The path of this process's scratch file ending in @p extension (".h5", ".csv", ...), holding
/// @p bytes. libFuzzer runs one input at a time per process, so rewriting it in place is safe.
inline std::string write_input(std::string_view bytes, const std::string& extension) {
  static std::map<std::string, std::string> paths;
  auto found = paths.find(extension);
  if (found == paths.end()) {
    const char* folder = std::getenv("TMPDIR");
    std::string pattern = std::string(folder && *folder ? folder : "/tmp") + "/cardiobo-fuzz-XXXXXX" + extension;
    std::vector<char> name(pattern.begin(), pattern.end());
    name.push_back('\0');
    const int descriptor = mkstemps(name.data(), static_cast<int>(extension.size()));
    if (descriptor < 0) {
      std::perror("cardiobo fuzz: mkstemps");
      std::abort();
    }
    close(descriptor);
    found = paths.emplace(extension, std::string(name.data())).first;
    // One file per process and extension, removed when the fuzzer exits normally.
    std::atexit([] {
      for (const auto& [unused, path] : paths) std::remove(path.c_str());
    });
  }
  std::FILE* file = std::fopen(found->second.c_str(), "wb");
  if (!file) {
    std::perror("cardiobo fuzz: fopen");
    std::abort();
  }
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), file) != bytes.size()) std::abort();
  std::fclose(file);
  return found->second;
}

/// Runs @p read_step; a cardiobo::Error is the reader refusing the input cleanly, which is fine.
/// Anything else escapes to libFuzzer (std::terminate → a reported crash).
template <class Step>
void expect_clean(Step&& read_step) {
  try {
    read_step();
  } catch (const cardiobo::Error&) {
  }
}

/// The input as text.
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// @p text cut at every occurrence of @p separator (always at least one piece).
inline std::vector<std::string_view> split(std::string_view text, std::string_view separator) {
  std::vector<std::string_view> pieces;
  for (std::size_t start = 0;;) {
    const std::size_t at = text.find(separator, start);
    if (at == std::string_view::npos) {
      pieces.push_back(text.substr(start));
      return pieces;
    }
    pieces.push_back(text.substr(start, at - start));
    start = at + separator.size();
  }
}

}  // namespace cardiobo::fuzz
