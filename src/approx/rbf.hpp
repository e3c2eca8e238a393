#pragma once
/// \file
/// A normalised Gaussian radial-basis-function network on a box of R^3 (the decomposed
/// fishery learners' Q_j(f, a_j, a_-j), paper footnote 4), with its gradients.
///
/// Axes k = 0, 1, 2 with G_k centres c_{k,0..G_k-1} evenly spaced on [lo_k, hi_k]
/// (spacing h_k = (hi_k - lo_k) / (G_k - 1)) and width sigma_k = width * h_k. A point x is
/// first clamped to the box. Per axis
///   g_{k,i}(x) = exp(-(x_k - c_{k,i})^2 / (2 sigma_k^2)),   u_{k,i} = g_{k,i} / sum_l g_{k,l},
/// and the features are the tensor products phi_{ijl}(x) = u_{0,i} u_{1,j} u_{2,l}: the
/// normalised Gaussian kernels exp(-sum_k (x_k - c_k)^2 / (2 sigma_k^2)) / sum_c (...), since
/// the normalising sum of a product kernel over a tensor grid factorises. The network is
///   Q(x) = sum_{ijl} w_{ijl} phi_{ijl}(x).
/// Facts used by the learners (docs/worlds/fishery.md, "Learners"):
///   phi >= 0 and sum phi = 1, so min w <= Q(x) <= max w; and the step w += s phi(x) moves
///   Q(y) by s phi(x).phi(y), which lies in [0, s] (Cauchy-Schwarz and ||phi||_2 <= 1), and by
///   s ||phi(x)||^2 in (0, s] at y = x itself: a step never overshoots its target.
/// Derivatives (inside the box): d u_{k,i} / d x_k = u_{k,i} (v_{k,i} - sum_l u_{k,l} v_{k,l}),
/// v_{k,i} = -(x_k - c_{k,i}) / sigma_k^2. At a clamped coordinate the derivative is taken
/// from the inside (the box's faces are where the learners' efforts live).
#include <array>
#include <vector>

#include <Eigen/Core>

namespace qdecomp::approx {

struct RbfAxis {
  double lo = 0, hi = 1;
  int centres = 9;  ///< G >= 2
};

class NormalizedRbf3 {
 public:
  /// width: sigma_k / h_k (default 1: neighbouring kernels cross at exp(-1/2)).
  NormalizedRbf3(std::array<RbfAxis, 3> axes, double width = 1.0, double initial_weight = 0.0);

  int size() const { return static_cast<int>(weights_.size()); }
  const std::array<RbfAxis, 3>& axes() const { return axes_; }
  double width() const { return width_; }
  Eigen::VectorXd& weights() { return weights_; }
  const Eigen::VectorXd& weights() const { return weights_; }
  /// The flat index of centre (i, j, l): (i G_1 + j) G_2 + l.
  int index(int i, int j, int l) const { return (i * axes_[1].centres + j) * axes_[2].centres + l; }

  /// The normalised kernel values of one axis (u_{k,.}) and their derivatives.
  void axis_features(int k, double x, double* u, double* du = nullptr) const;

  double value(const std::array<double, 3>& x) const;
  /// Q(x) and dQ/dx.
  double value_and_gradient(const std::array<double, 3>& x, std::array<double, 3>& grad) const;
  /// phi(x) (size() entries, summing to 1).
  Eigen::VectorXd features(const std::array<double, 3>& x) const;
  /// ||phi(x)||^2 = prod_k ||u_k(x_k)||^2 (in (0, 1]).
  double feature_norm2(const std::array<double, 3>& x) const;
  /// w += step * phi(x).
  void add_to_weights(const std::array<double, 3>& x, double step);

  /// Q with axis 0 fixed at x0, as a function of (x1, x2): the contraction
  /// W_{jl} = sum_i w_{ijl} u_{0,i}(x0), so that Q(x0, x1, x2) = sum_{jl} W_{jl} u_{1,j} u_{2,l}.
  /// (The arbitrator evaluates every boat at one stock many times.)
  class Slice {
   public:
    double value(double x1, double x2) const;
    /// The same value from precomputed axis features u_1(x1), u_2(x2) (axis_features of the
    /// network's axes 1 and 2): bitwise equal to value(x1, x2).
    double value_from_features(const double* u1, const double* u2) const;
    /// Q and (dQ/dx1, dQ/dx2).
    double value_and_gradient(double x1, double x2, double& d1, double& d2) const;
    const NormalizedRbf3& network() const { return *net_; }
    /// The values on a tensor grid of points (x1_p, x2_q): the P x Q matrix U_1^T W U_2, given
    /// the columns U_1(., p) = u_1(x1_p) (G_1 x P) and U_2(., q) = u_2(x2_q) (G_2 x Q). Two
    /// matrix products in the cheaper association, min(P G_2 (G_1 + Q), G_1 Q (G_2 + P))
    /// multiply-adds instead of P Q G_1 G_2;
    /// equal to value() at each point up to rounding (another summation order).
    Eigen::MatrixXd grid_values(const Eigen::MatrixXd& u1, const Eigen::MatrixXd& u2) const;
    /// The values at every centre (x1, x2) = (c_{1,j}, c_{2,l}) of the two free axes, as a
    /// G_1 x G_2 matrix: grid_values at U_k(i, j) = u_{k,i}(c_{k,j}), precomputed.
    Eigen::MatrixXd centre_values() const;

   private:
    friend class NormalizedRbf3;
    const NormalizedRbf3* net_ = nullptr;
    std::vector<double> contracted_;  ///< W, G_1 x G_2, row-major
  };
  Slice slice(double x0) const;

 private:
  std::array<RbfAxis, 3> axes_;
  double width_;
  std::array<double, 3> spacing_{}, inv_sigma2_{}, step_ratio_{};  // step_ratio = exp(-h^2/sigma^2)
  Eigen::VectorXd weights_;
  std::array<Eigen::MatrixXd, 3> centre_features_;  ///< U_k(i, j) = u_{k,i}(c_{k,j})
};

}  // namespace qdecomp::approx
