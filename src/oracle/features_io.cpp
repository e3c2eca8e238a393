#include "qdecomp/oracle/features_io.hpp"

#include <sstream>
#include <vector>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/line_reader.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/mdp/state_text.hpp"

namespace qdecomp::oracle {

namespace {

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

int find_action(const DecomposedMdp<Rational>& mdp, const std::string& where,
                const std::string& name) {
  for (int a = 0; a < mdp.num_actions(); ++a)
    if (mdp.action_label(a) == name) return a;
  const bool digits = !name.empty() && name.find_first_not_of("0123456789") == std::string::npos;
  if (digits) {
    try {
      return static_cast<int>(parse_decimal_integer(where, name, 0, mdp.num_actions() - 1));
    } catch (const InputError&) {
    }
  }
  throw InputError(where + ": no action '" + name + "' in the model");
}

}  // namespace

FeatureMatrix<Rational> read_features(std::istream& in, const std::string& source,
                                      const DecomposedMdp<Rational>& mdp) {
  LineReader lines(in, source, ModelFileLimits::max_line_bytes);
  std::string line;
  FeatureMatrix<Rational> phi;
  bool magic = false;
  std::vector<int> given_line;  // per pair: the line that gave it, 0 if none
  while (lines.next(line)) {
    const int n = lines.line_number();
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    const auto f = fields(line);
    if (f.empty() || f[0][0] == '#') continue;
    const std::string where = source + ":" + std::to_string(n);
    if (!magic) {
      if (f.size() != 2 || f[0] != "qdecomp-features" || f[1] != "1")
        throw InputError(where + ": expected the header 'qdecomp-features 1'");
      magic = true;
      continue;
    }
    if (f[0] == "features") {
      if (phi.num_features > 0) throw InputError(where + ": a second 'features' line");
      if (f.size() < 2) throw InputError(where + ": 'features F [names]' needs F");
      phi.num_features =
          static_cast<int>(parse_decimal_integer(where + ": features", f[1], 1, 1 << 20));
      if (f.size() > 2) {
        if (f.size() != 2 + static_cast<std::size_t>(phi.num_features))
          throw InputError(where + ": " + std::to_string(f.size() - 2) + " names for " +
                           std::to_string(phi.num_features) + " features");
        phi.names.assign(f.begin() + 2, f.end());
      }
      const auto total = mdp.num_pairs() * phi.num_features;
      if (total > (std::int64_t{1} << 31))
        throw InputError(where + ": " + std::to_string(total) +
                         " feature values (pairs x F) are too many");
      phi.values.assign(static_cast<std::size_t>(total), Rational(0));
      given_line.assign(static_cast<std::size_t>(mdp.num_pairs()), 0);
      continue;
    }
    if (f[0] != "phi")
      throw InputError(where + ": unknown keyword '" + f[0] + "' (expected 'features' or 'phi')");
    if (phi.num_features == 0) throw InputError(where + ": 'phi' before the 'features' line");
    if (f.size() != 3 + static_cast<std::size_t>(phi.num_features))
      throw InputError(where + ": 'phi STATE ACTION' needs " + std::to_string(phi.num_features) +
                       " values, found " + std::to_string(f.size() < 3 ? 0 : f.size() - 3));
    const int s = find_state(mdp, where, f[1]);
    const int a = find_action(mdp, where, f[2]);
    if (mdp.is_terminal(s))
      throw InputError(where + ": state '" + mdp.state_label(s) + "' is terminal (no features)");
    if (!mdp.is_available(s, a))
      throw InputError(where + ": action '" + mdp.action_label(a) + "' is not available at '" +
                       mdp.state_label(s) + "'");
    const auto p = mdp.pair(s, a);
    if (given_line[p])
      throw InputError(where + ": the pair (" + mdp.state_label(s) + ", " + mdp.action_label(a) +
                       ") was given on line " + std::to_string(given_line[p]));
    given_line[p] = n;
    for (int k = 0; k < phi.num_features; ++k) {
      std::string why;
      const auto v = parse_rational(f[3 + k], &why);
      if (!v)
        throw InputError(where + ": feature " + std::to_string(k + 1) + ": '" +
                         abbreviated(f[3 + k]) + "' is not an exact number" +
                         (why.empty() ? "" : " (" + why + ")"));
      phi.values[p * phi.num_features + k] = *v;
    }
  }
  if (!magic) throw InputError(source + ": empty (expected the header 'qdecomp-features 1')");
  if (phi.num_features == 0) throw InputError(source + ": no 'features' line");
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a : mdp.available_actions(s))
      if (!given_line[mdp.pair(s, a)])
        throw InputError(source + ": no 'phi' line for the pair (" + mdp.state_label(s) + ", " +
                         mdp.action_label(a) + ")");
  }
  return phi;
}

FeatureMatrix<Rational> read_features_file(const std::string& path,
                                           const DecomposedMdp<Rational>& mdp) {
  std::istringstream in(read_regular_file(path));
  return read_features(in, path, mdp);
}

}  // namespace qdecomp::oracle
