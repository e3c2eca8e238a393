#include "qdecomp/experiments/format.hpp"

#include <cmath>
#include <cstdio>

namespace qdecomp::experiments {

std::string csv_row(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i) line += ',';
    const std::string& f = fields[i];
    if (f.find_first_of(",\"\n\r") == std::string::npos) {
      line += f;
      continue;
    }
    line += '"';
    for (char c : f) {
      if (c == '"') line += '"';
      line += c;
    }
    line += '"';
  }
  return line + "\n";
}

std::string format_bound(double bound) {
  return qdecomp::format_bound(bound);
}

std::string certificate_line(const Certificate& c) {
  std::string d = std::string(to_string(c.status)) + ", " + to_string(c.accuracy);
  if (c.accuracy != Accuracy::exact) {
    d += ", bound " + format_bound(c.bound);
    if (std::isfinite(c.residual)) d += ", residual " + format_bound(c.residual);
  }
  d += ", " + std::to_string(c.iterations) + " iterations, method " + c.method;
  return d;
}

std::string escape_markdown(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '|' || c == '*' || c == '_' || c == '~') o += '\\';
    o += c;
  }
  return o;
}

nlohmann::json certificate_json(const Certificate& c) {
  nlohmann::json j;
  j["status"] = to_string(c.status);
  j["accuracy"] = to_string(c.accuracy);
  j["bound"] = std::isfinite(c.bound) ? nlohmann::json(c.bound) : nlohmann::json("inf");
  j["iterations"] = c.iterations;
  j["residual"] = std::isfinite(c.residual) ? nlohmann::json(c.residual) : nlohmann::json(nullptr);
  j["method"] = c.method;
  j["worst_state"] = c.worst_state;
  j["message"] = c.message;
  if (!c.improper_states.empty()) j["improper_states"] = c.improper_states;
  return j;
}

}  // namespace qdecomp::experiments
