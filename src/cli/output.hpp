#pragma once
/// \file
/// Small output helpers for the CLI: value formatting, aligned text tables, CSV quoting, and
/// writing the result to stdout or atomically to a file.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include <fmt/format.h>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/mdp/state_text.hpp"
#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp::cli {

enum class Format { table, csv, json };

/// Exact values print as fractions ("3/2"), doubles as their shortest round-trip decimal.
template <class Scalar>
std::string show(const Scalar& x) {
  return ScalarTraits<Scalar>::format(x);
}
template <class Scalar>
double approx(const Scalar& x) {
  return ScalarTraits<Scalar>::to_double(x);
}
/// "3/2 (1.5)" for non-integer rationals, the plain value otherwise.
std::string show_with_decimal(const Rational& x);
inline std::string show_with_decimal(double x) {
  return show(x);
}

/// A shortest-round-trip decimal for bounds ("0", "2.2e-16", "inf").
std::string show_bound(double x);

/// The states a command shows: those named by --states (labels or indices), in the order
/// given; else every state, or in the table format of a model of more than 50 states the first
/// 20, with a note saying so in *note.
template <class Scalar>
std::vector<int> select_states(const DecomposedMdp<Scalar>& mdp,
                               const std::vector<std::string>& names, Format f, std::string* note) {
  std::vector<int> out;
  if (names.empty()) {
    const int limit = f == Format::table && mdp.num_states() > 50 ? 20 : mdp.num_states();
    for (int s = 0; s < limit; ++s) out.push_back(s);
    if (limit < mdp.num_states())
      *note =
          fmt::format("(showing the first {} of {} states; use --states or --format csv for more)",
                      limit, mdp.num_states());
    return out;
  }
  for (const auto& n : names) out.push_back(find_state(mdp, "--states", n));
  return out;
}

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string render() const;  ///< aligned columns, two spaces apart
};

/// One CSV line (RFC 4180 quoting), shared with src/experiments.
std::string csv_line(const std::vector<std::string>& fields);

/// Writes `content` to `path` atomically, or to stdout when path is empty or "-".
void emit(const std::string& path, const std::string& content);

/// A file a command reads or writes, with the option (or argument) that names it.
struct NamedFile {
  std::string option, path;
};
/// Refuses, before any work, an output that is one of the inputs or another output (the same
/// file: equivalent when both exist, else the same absolute path after resolving what exists),
/// so that `-o m.qdm` never replaces the model being solved and `-o x --save-pi-star x` never
/// replaces one result with another. Empty paths and "-" (stdout) are skipped. InputError
/// naming both options.
void refuse_overlapping_files(const std::vector<NamedFile>& inputs,
                              const std::vector<NamedFile>& outputs);

}  // namespace qdecomp::cli
