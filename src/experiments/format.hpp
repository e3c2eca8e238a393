#pragma once
/// \file
/// Formatting shared by the experiments (tables, maps, reports): CSV rows and Markdown cells.
/// Certificates render themselves (solvers/certificate.hpp: to_json, brief_report,
/// full_report; format_bound for a bound).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp::experiments {

/// One CSV line (RFC 4180 quoting), ending in "\n".
std::string csv_row(const std::vector<std::string>& fields);

/// Escapes | * _ ~ for Markdown table cells.
std::string escape_markdown(const std::string& s);

}  // namespace qdecomp::experiments
