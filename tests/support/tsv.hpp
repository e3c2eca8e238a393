#pragma once
// Tab-separated catalogue files of the tests (tests/data/*/EXPECTED.tsv, CASES.tsv): one record
// a line, '#' comment lines and empty lines skipped, fields split at every tab.
#include <fstream>
#include <string>
#include <vector>

namespace qdecomp::testing {

inline std::vector<std::vector<std::string>> read_tsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> out;
  std::string l;
  while (std::getline(in, l)) {
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::string> f;
    std::size_t start = 0;
    for (;;) {
      const auto tab = l.find('\t', start);
      f.push_back(l.substr(start, tab == std::string::npos ? std::string::npos : tab - start));
      if (tab == std::string::npos) break;
      start = tab + 1;
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace qdecomp::testing
