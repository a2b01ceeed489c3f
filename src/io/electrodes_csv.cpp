// Electrode tables (.csv, name,x,y,z): read_electrodes_csv and write_electrodes_csv.

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/surface_io.hpp"
#include "io/surface_formats.hpp"
#include "io/text_fields.hpp"

namespace cardiobo {

namespace {

using surface_formats::exact_text_stream;
using surface_formats::in_quotes;
using surface_formats::lowercase;
using text::parse_double;
using text::read_whole_file;
using text::split_csv;
using text::split_lines;
using text::trim;

std::string default_electrode_name(std::size_t index) {
  std::ostringstream name;
  name << 'E' << std::setw(3) << std::setfill('0') << index + 1;
  return name.str();
}

}  // namespace

ElectrodeTable read_electrodes_csv(const std::string& path) {
  const std::string content = read_whole_file(path);
  // Column positions of name, x, y, z in a row; name is −1 when the file has none.
  int name_column = -1;
  int xyz_columns[3] = {0, 1, 2};
  std::size_t n_columns = 0;
  bool layout_known = false;
  const char* axis_names[3] = {"x", "y", "z"};

  std::vector<std::string> names;
  std::vector<double> coordinates;
  std::map<std::string, long> first_line_of_name;

  const auto lines = split_lines(content);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const long line_number = static_cast<long>(i) + 1;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    const std::string_view line = trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const auto fields = split_csv(line);

    if (!layout_known) {
      layout_known = true;
      n_columns = fields.size();
      // Data rows hold three numbers; a header holds column names, none of them a number.
      const bool is_header = std::none_of(fields.begin(), fields.end(), [](std::string_view f) {
        double ignored = 0.0;
        return parse_double(f, ignored);
      });
      if (is_header) {
        int found[4] = {-1, -1, -1, -1};  // name, x, y, z
        const char* known[4] = {"name", "x", "y", "z"};
        for (std::size_t c = 0; c < fields.size(); ++c) {
          const std::string column = lowercase(fields[c]);
          const auto match = std::find_if(std::begin(known), std::end(known),
                                          [&](const char* k) { return column == k; });
          if (match == std::end(known)) {
            throw FileError(where + "header: unknown column " + in_quotes(fields[c]) +
                            " (expected name, x, y, z)");
          }
          int& slot = found[match - std::begin(known)];
          if (slot >= 0) {
            throw FileError(where + "header: column " + in_quotes(column) + " appears twice");
          }
          slot = static_cast<int>(c);
        }
        for (int k = 0; k < 3; ++k) {
          if (found[k + 1] < 0) {
            throw FileError(where + "header: no column '" + std::string(axis_names[k]) + "'");
          }
          xyz_columns[k] = found[k + 1];
        }
        name_column = found[0];
        continue;
      }
      if (n_columns == 4) {
        name_column = 0;
        for (int k = 0; k < 3; ++k) xyz_columns[k] = k + 1;
      } else if (n_columns != 3) {
        throw FileError(where + "expected 3 (x,y,z) or 4 (name,x,y,z) columns, found " +
                        std::to_string(n_columns));
      }
    }

    if (fields.size() != n_columns) {
      throw FileError(where + "expected " + std::to_string(n_columns) + " columns, found " +
                      std::to_string(fields.size()));
    }
    for (int k = 0; k < 3; ++k) {
      const std::string_view field = fields[static_cast<std::size_t>(xyz_columns[k])];
      double value = 0.0;
      if (!parse_double(field, value)) {
        throw FileError(where + axis_names[k] + ": " + in_quotes(field) + " is not a number");
      }
      if (!std::isfinite(value)) {
        throw FileError(where + axis_names[k] + ": " + in_quotes(field) + " is not finite");
      }
      coordinates.push_back(value);
    }
    std::string name = name_column >= 0 ? std::string(fields[static_cast<std::size_t>(name_column)])
                                        : default_electrode_name(names.size());
    if (name.empty()) throw FileError(where + "name: empty");
    const auto [previous, inserted] = first_line_of_name.emplace(name, line_number);
    if (!inserted) {
      throw FileError(where + "name: " + in_quotes(name) + " already used on line " +
                      std::to_string(previous->second));
    }
    names.push_back(std::move(name));
  }
  if (names.empty()) throw FileError(path + ": no electrodes");

  ElectrodeTable table;
  table.names = std::move(names);
  table.positions = Eigen::Map<const Points>(coordinates.data(),
                                             static_cast<Eigen::Index>(coordinates.size() / 3), 3);
  return table;
}

void write_electrodes_csv(const std::string& path, const ElectrodeTable& table) {
  if (static_cast<Eigen::Index>(table.names.size()) != table.positions.rows()) {
    throw InputError(path + ": electrodes: " + std::to_string(table.names.size()) + " names for " +
                     std::to_string(table.positions.rows()) + " positions");
  }
  auto out = exact_text_stream();
  out << "name,x,y,z\n";
  for (std::size_t i = 0; i < table.names.size(); ++i) {
    const std::string& name = table.names[i];
    const std::string where = path + ": electrode " + std::to_string(i) + ": ";
    // The reader trims fields, splits on commas and skips lines starting with '#'; a name that
    // would not survive that is refused rather than written wrongly.
    if (name.empty() || name.front() == '#' || name.find_first_of(",\n\r") != std::string::npos ||
        trim(name).size() != name.size()) {
      throw InputError(where + "name " + in_quotes(name) +
                       " cannot be stored in CSV (empty, leading '#', comma, line break or "
                       "surrounding spaces)");
    }
    const auto row = table.positions.row(static_cast<Eigen::Index>(i));
    if (!row.allFinite()) throw InputError(where + "position is not finite");
    out << name << ',' << row(0) << ',' << row(1) << ',' << row(2) << '\n';
  }
  write_text_file_atomically(path, out.str());
}

}  // namespace cardiobo
