#pragma once
/// \file
/// Running gnuplot (Debian package gnuplot-nox, installed by scripts/install-deps.sh) as a
/// subprocess on a generated script, in a private temporary directory.
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/learn/learner.hpp"

namespace qdecomp::experiments {

/// An external tool is missing or failed (not bad input, not a bug of ours).
class ToolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The line style of a learner in every learning-curve figure (Figures 2, 3 and 4): a colour
/// and a dash type ("#d95f02", "dt 2" for local Q, ...), so that one learner looks the same
/// everywhere.
std::pair<const char*, const char*> learner_line_style(learn::LearnMethod m);

/// The gnuplot executable: $QDECOMP_GNUPLOT if set, else "gnuplot" found on PATH.
/// Throws ToolError with installation advice if it cannot be found.
std::string find_gnuplot();

/// Writes `inputs` (file name -> content) into a fresh temporary directory, runs
/// `gnuplot script.gp` there with `script` as script.gp, and returns the contents of the
/// requested output files (names relative to that directory). The directory is removed.
/// Throws ToolError (with gnuplot's stderr) if gnuplot fails or an output is missing.
std::map<std::string, std::string> run_gnuplot(const std::string& script,
                                               const std::map<std::string, std::string>& inputs,
                                               const std::vector<std::string>& outputs);

/// One figure in two files from one script: `name`.png (pngcairo) and `name`.svg (white
/// background), both width x height, with the same fonts in every figure of the project.
/// `body` sets the axes and plots (a missing final newline is added); `inputs` as run_gnuplot.
struct PngAndSvg {
  std::string png, svg;
};
PngAndSvg plot_png_and_svg(const std::string& name, int width, int height, const std::string& body,
                           const std::map<std::string, std::string>& inputs);

}  // namespace qdecomp::experiments
