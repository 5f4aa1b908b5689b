#pragma once
// The CSV quoting of Kessler's result files (RFC 4180): a field that holds a comma or a quote is
// written inside quotes, a quote in it as "", and split_csv_line reads such a line back.

#include <string>
#include <vector>

namespace kessler {

// The field as written: unchanged, or quoted when it holds a comma or a quote.
[[nodiscard]] std::string csv_field(const std::string& s);
// The same field always quoted (free text such as a mission string).
[[nodiscard]] std::string csv_quoted(const std::string& s);
// One line (without its newline) split into fields: commas inside quotes stay in the field, ""
// inside quotes is one quote. The inverse of joining csv_field / csv_quoted values with commas.
[[nodiscard]] std::vector<std::string> split_csv_line(const std::string& line);

}  // namespace kessler
