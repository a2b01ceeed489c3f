// Recorded ECGs as delimited text. The first byte picks the extension and the options the reader
// is given: bits 0–1 .csv/.tsv/.txt, bit 2 times in seconds, bit 3 no time column (a sampling
// rate instead), bit 4 the time column named "t_ms" (as `ecg export` writes it).

#include <cstddef>
#include <cstdint>

#include "cardiobo/io/ecg_table.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t choice = data[0];
  static const char* const extensions[] = {".csv", ".tsv", ".txt", ".csv"};
  const std::string path = fuzz::write_input(fuzz::as_text(data + 1, size - 1), extensions[choice & 3]);
  EcgTableOptions options;
  if (choice & 4) options.ms_per_time_unit = 1000.0;
  if (choice & 8) options.rate_hz = 500.0;
  if (choice & 16) options.time_column = "t_ms";
  fuzz::expect_clean([&] { read_ecg_recording(path, options); });
  return 0;
}
