#include "qdecomp/experiments/gnuplot.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace qdecomp::experiments {

using learn::LearnMethod;

std::pair<const char*, const char*> learner_line_style(LearnMethod m) {
  switch (m) {
    case LearnMethod::local_q:
      return {"#d95f02", "dt 2"};
    case LearnMethod::local_sarsa:
      return {"#1b9e77", "dt 1"};
    case LearnMethod::global_q:
      return {"#7570b3", "dt 4"};
    case LearnMethod::global_sarsa:
      return {"#e7298a", "dt 3"};
  }
  return {"#000000", "dt 1"};
}
namespace {

namespace fs = std::filesystem;

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

void write_all(const fs::path& p, const std::string& content) {
  std::ofstream out(p, std::ios::binary);
  out << content;
  if (!out) throw ToolError("cannot write the temporary file " + p.string());
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

const char* kAdvice =
    "gnuplot is needed to draw the figures: install the Debian package gnuplot-nox "
    "(bash scripts/install-deps.sh does it), or set QDECOMP_GNUPLOT to its path";

}  // namespace

std::string find_gnuplot() {
  if (const char* env = std::getenv("QDECOMP_GNUPLOT"); env && *env) {
    if (::access(env, X_OK) != 0)
      throw ToolError(std::string("QDECOMP_GNUPLOT=") + env + " is not an executable file; " +
                      kAdvice);
    return env;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / "gnuplot";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  throw ToolError(std::string("gnuplot not found on PATH; ") + kAdvice);
}

std::map<std::string, std::string> run_gnuplot(const std::string& script,
                                               const std::map<std::string, std::string>& inputs,
                                               const std::vector<std::string>& outputs) {
  const std::string exe = find_gnuplot();
  std::string pattern = (fs::temp_directory_path() / "qdecomp-gnuplot.XXXXXX").string();
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) throw ToolError("cannot create a temporary directory for gnuplot");
  const fs::path dir(buf.data());
  struct Cleanup {
    fs::path d;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  } cleanup{dir};
  for (const auto& [name, content] : inputs) write_all(dir / name, content);
  write_all(dir / "script.gp", script);
  const std::string cmd = "cd " + shell_quote(dir.string()) + " && " + shell_quote(exe) +
                          " script.gp >gnuplot.log 2>&1";
  const int rc = std::system(cmd.c_str());
  const bool ok = rc != -1 && WIFEXITED(rc) && WEXITSTATUS(rc) == 0;
  if (!ok) {
    std::string log = read_all(dir / "gnuplot.log");
    if (log.size() > 2000) log = log.substr(0, 2000) + "...";
    throw ToolError("gnuplot (" + exe + ") failed" +
                    (rc != -1 && WIFEXITED(rc)
                         ? " with exit code " + std::to_string(WEXITSTATUS(rc))
                         : std::string()) +
                    ": " + log);
  }
  std::map<std::string, std::string> out;
  for (const auto& name : outputs) {
    if (!fs::exists(dir / name) || fs::file_size(dir / name) == 0)
      throw ToolError("gnuplot did not write " + name + ": " + read_all(dir / "gnuplot.log"));
    out[name] = read_all(dir / name);
  }
  return out;
}

PngAndSvg plot_png_and_svg(const std::string& name, int width, int height, const std::string& body,
                           const std::map<std::string, std::string>& inputs) {
  const std::string size = std::to_string(width) + "," + std::to_string(height);
  const std::string script =
      "set terminal pngcairo size " + size + " enhanced font \"DejaVu Sans,12\"\n" +
      "set output \"" + name + ".png\"\n" + body +
      (body.empty() || body.back() != '\n' ? "\n" : "") + "set terminal svg size " + size +
      " enhanced font \"DejaVu Sans,12\" background rgb \"white\"\nset output \"" + name +
      ".svg\"\nreplot\nunset output\n";
  auto out = run_gnuplot(script, inputs, {name + ".png", name + ".svg"});
  return {out[name + ".png"], out[name + ".svg"]};
}

}  // namespace qdecomp::experiments
