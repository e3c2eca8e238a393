#include "cli/output.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "experiments/format.hpp"
#include "mdp/atomic_file.hpp"

namespace qdecomp::cli {

std::string show_with_decimal(const Rational& x) {
  if (x.get_den() == 1) return format_rational(x);
  return format_rational(x) + " (" + ScalarTraits<double>::format(to_double_nearest(x)) + ")";
}

std::string show_bound(double x) {
  return experiments::format_bound(x);
}

std::string Table::render() const {
  std::vector<std::size_t> width(header.size(), 0);
  for (std::size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& r : rows)
    for (std::size_t c = 0; c < r.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], r[c].size());
  std::ostringstream os;
  auto line = [&](const std::vector<std::string>& r) {
    std::string l;
    for (std::size_t c = 0; c < r.size(); ++c) {
      l += r[c];
      if (c + 1 < r.size()) l += std::string(width[c] - r[c].size() + 2, ' ');
    }
    while (!l.empty() && l.back() == ' ') l.pop_back();
    os << "  " << l << '\n';
  };
  line(header);
  for (const auto& r : rows) line(r);
  return os.str();
}

std::string csv_line(const std::vector<std::string>& fields) {
  return experiments::csv_row(fields);
}

nlohmann::json to_json(const Certificate& c) {
  return experiments::certificate_json(c);
}

std::string describe(const Certificate& c) {
  std::string d = std::string(to_string(c.status)) + ", " + to_string(c.accuracy);
  if (c.accuracy == Accuracy::certified_bound)
    d += ", bound " + show_bound(c.bound);
  else if (c.accuracy == Accuracy::estimated)
    d += std::isfinite(c.bound) ? ", no proven bound (estimate " + show_bound(c.bound) + ")"
                                : ", no proven bound";
  if (std::isfinite(c.residual) && c.accuracy != Accuracy::exact)
    d += ", residual " + show_bound(c.residual);
  d += ", " + std::to_string(c.iterations) + " iterations, " + c.method;
  if (c.worst_state >= 0 && c.accuracy != Accuracy::exact)
    d += ", worst state " + std::to_string(c.worst_state);
  if (!c.improper_states.empty()) {
    d += c.status == SolveStatus::unbounded ? ", +infinity at states" : ", improper at states";
    for (std::size_t i = 0; i < c.improper_states.size() && i < 10; ++i)
      d += " " + std::to_string(c.improper_states[i]);
    if (c.improper_states.size() > 10) d += " ...";
  }
  if (!c.message.empty()) d += "\n    note: " + c.message;
  return d;
}

void emit(const std::string& path, const std::string& content) {
  if (path.empty() || path == "-") {
    write_stdout(content);
    return;
  }
  write_file_atomically(path, content);
}

}  // namespace qdecomp::cli
