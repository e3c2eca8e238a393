#include "qdecomp/cli/output.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/option_names.hpp"

namespace qdecomp::cli {

std::string show_with_decimal(const Rational& x) {
  if (x.get_den() == 1) return format_rational(x);
  return format_rational(x) + " (" + ScalarTraits<double>::format(to_double_nearest(x)) + ")";
}

std::string show_bound(double x) {
  return qdecomp::format_bound(x);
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

void install_option_names() {
  OptionNames n;
  n.exact = "--exact";
  n.tolerance = "--tolerance";
  n.threads = "--threads";
  n.gamma = "--gamma G";
  n.discount_as_sink = "--discount-as-sink";
  n.formats = "--from/--to";
  n.stock_step = "--stock-step";
  n.effort_levels = "--effort-levels";
  set_option_names(n);
}

namespace {
bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ea, eb;
  if (fs::exists(a, ea) && fs::exists(b, eb)) return fs::equivalent(a, b, ea);
  return fs::weakly_canonical(fs::absolute(a), ea) == fs::weakly_canonical(fs::absolute(b), eb);
}
}  // namespace

void refuse_overlapping_files(const std::vector<NamedFile>& inputs,
                              const std::vector<NamedFile>& outputs) {
  const auto skip = [](const NamedFile& f) { return f.path.empty() || f.path == "-"; };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    if (skip(outputs[i])) continue;
    for (const auto& in : inputs)
      if (!skip(in) && same_file(outputs[i].path, in.path))
        throw InputError(outputs[i].option + ": '" + outputs[i].path + "' is the " + in.option +
                         " (an output never replaces an input: write elsewhere)");
    for (std::size_t k = 0; k < i; ++k)
      if (!skip(outputs[k]) && same_file(outputs[i].path, outputs[k].path))
        throw InputError(outputs[i].option + " and " + outputs[k].option + " name the same file '" +
                         outputs[i].path + "' (one would replace the other)");
  }
}

void emit(const std::string& path, const std::string& content) {
  if (path.empty() || path == "-") {
    write_stdout(content);
    return;
  }
  write_file_atomically(path, content);
}

}  // namespace qdecomp::cli
