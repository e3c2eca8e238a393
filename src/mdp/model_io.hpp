#pragma once
/// \file
/// The versioned text formats for models (`.qdm`, first line `qdecomp-model 1`) and policies
/// (`.qdp`, first line `qdecomp-policy 1`). The full grammar, exactness rules, canonical form and
/// error behaviour are in docs/model-format.md.
///
/// Reading is exact: every number is parsed with parse_rational, so a model read as Rational is
/// exactly the model the file denotes; a double model is `read_model(...).convert<double>()`.
/// Every reading error is an InputError whose message starts with `SOURCE:LINE: ` and names the
/// field. Writers emit the canonical form, so write(read(x)) == x for canonical files.
#include <cstdint>
#include <iosfwd>
#include <string>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"

namespace qdecomp {

/// Limits enforced by the reader before anything proportional to a declared size is allocated.
/// Pairs of terminal states cost no line in a file but 9 bytes each in the model, so the pair
/// limit bounds what a short file can make the reader allocate (about 150 MB).
struct ModelFileLimits {
  static constexpr long long max_states = 1LL << 24;
  static constexpr long long max_actions = 4096;  // the builder checks names pairwise
  static constexpr long long max_components = 4096;
  static constexpr long long max_pairs = 1LL << 24;                    ///< states * actions
  static constexpr std::size_t max_line_bytes = std::size_t{1} << 24;  ///< 16 MiB per line
};

/// Reads a model file. `source_name` is used as the SOURCE in messages.
DecomposedMdp<Rational> read_model(std::istream& in, const std::string& source_name);
/// Reads the file at `path` (SOURCE in messages is `path`).
DecomposedMdp<Rational> read_model_file(const std::string& path);
/// Input files must be regular files: a FIFO without a writer would block forever, a device
/// such as /dev/zero never ends, and a file's size bounds what its reader reserves. InputError
/// naming `path` and what it is otherwise (every model reader calls it before opening).
void require_regular_input(const std::string& path);
/// The bytes of the input file `path`, read by the one check every reader uses: opened without
/// blocking (a FIFO without a writer never stops a reader), refused unless it is a regular file
/// (a symbolic link is followed: one to /dev/zero is a character device), and refused when it
/// holds more than `max_bytes` (before anything is read). InputError naming `path` and why.
std::string read_regular_file(const std::string& path,
                              std::uintmax_t max_bytes = std::uintmax_t{1} << 34);
/// Which path read_model_file_double took.
enum class DoubleReadPath {
  rows,     ///< one pass straight into the model's CSR arrays (the file's rows in pair order)
  records,  ///< rows out of pair order: a second pass that keeps a record per transition
  exact,    ///< the exact reader, then convert<double>()
};

/// The double model of the file: bitwise `read_model_file(path).convert<double>()` (the same
/// numbers, CSR, names, representation_error and errors), read without rationals when every
/// probability is a decimal of at most 19 significant digits and 19 decimal places (its row
/// sums are then checked exactly in fixed point at scale 10^19), every reward a decimal of at
/// most 19 significant digits that is a normal double or 0, and the file is valid; otherwise
/// (fractions, long numbers, any error) the file is read again by the exact reader, which
/// decides and names any problem. When the transitions of each (s,a) are consecutive and the
/// pairs come in order (canonical files; the successors of a pair may come in any order), the
/// lines go straight into the model's arrays, which are reserved once from the file's line
/// count: the read then holds little more than the model itself. `taken` (optional) says which
/// path was taken. docs/model-format.md, "Reading into double".
DecomposedMdp<double> read_model_file_double(const std::string& path,
                                             DoubleReadPath* taken = nullptr);

/// Writes the canonical form. `comment` (may be multi-line) is written as `#` lines right after
/// the version line, e.g. to record which command generated the file. Throws InputError if a
/// name cannot be represented in the format (see docs/model-format.md, "Names").
void write_model(std::ostream& out, const DecomposedMdp<Rational>& mdp,
                 const std::string& comment = "");
/// Writes each double as its shortest round-trip decimal, so that
/// `read_model(...).convert<double>()` is bitwise the same model (except that -0.0 is written as
/// 0). Throws InputError if the written decimals of a row do not sum to exactly 1 (the file would
/// not read back) or a name cannot be represented.
void write_model(std::ostream& out, const DecomposedMdp<double>& mdp,
                 const std::string& comment = "");
/// Atomic: writes a temporary file in the same directory, then renames it over `path`.
void write_model_file(const std::string& path, const DecomposedMdp<Rational>& mdp,
                      const std::string& comment = "");
void write_model_file(const std::string& path, const DecomposedMdp<double>& mdp,
                      const std::string& comment = "");

/// Reads a policy file for `mdp`; the result has passed validate_policy.
Policy<Rational> read_policy(std::istream& in, const std::string& source_name,
                             const DecomposedMdp<Rational>& mdp);
Policy<Rational> read_policy_file(const std::string& path, const DecomposedMdp<Rational>& mdp);

/// Writes the canonical policy form (validates the policy first).
void write_policy(std::ostream& out, const DecomposedMdp<Rational>& mdp,
                  const Policy<Rational>& policy);
void write_policy(std::ostream& out, const DecomposedMdp<double>& mdp,
                  const Policy<double>& policy);
void write_policy_file(const std::string& path, const DecomposedMdp<Rational>& mdp,
                       const Policy<Rational>& policy);

}  // namespace qdecomp
