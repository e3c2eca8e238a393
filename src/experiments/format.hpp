#pragma once
/// \file
/// Formatting shared by the experiments (tables, maps, reports): CSV rows, bounds and
/// certificates as one line of text or as JSON.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp::experiments {

/// One CSV line (RFC 4180 quoting), ending in "\n".
std::string csv_row(const std::vector<std::string>& fields);

/// A bound with three significant digits rounded up ("0", "2.23e-16", "inf"):
/// qdecomp::format_bound (solvers/certificate.hpp).
std::string format_bound(double bound);

/// "converged, certified-bound, bound 2.2e-16, residual ..., 3 iterations, method M" (the
/// free-text message is left out; it is in certificate_json).
std::string certificate_line(const Certificate& c);

/// Escapes | * _ ~ for Markdown table cells.
std::string escape_markdown(const std::string& s);

/// The certificate as JSON (including its message).
nlohmann::json certificate_json(const Certificate& c);

}  // namespace qdecomp::experiments
