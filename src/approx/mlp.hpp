#pragma once
/// \file
/// A one-hidden-layer sigmoid network (the monolithic fishery learners' Q(f, a_1..a_n), paper
/// Section 5.2: "a sigmoid neural network with a hidden layer of 100 nodes"), with its
/// gradients in the parameters and in the inputs, written with Eigen.
///
///   z = (x - lo) ./ (hi - lo) * 2 - 1       inputs scaled to [-1, 1] (per coordinate box)
///   h = s(W z + b),  s(t) = 1 / (1 + e^-t)  H hidden units
///   y = scale (v . h + c)                   one linear output, in the units of `scale`
/// Parameters theta = (W, b, v, c). Initialisation (Glorot & Bengio 2010, uniform): W_ik and
/// v_i uniform on +-sqrt(6 / (fan_in + fan_out)), b = 0, c = 0, drawn in the order W
/// (row-major), v from the given stream.
/// Gradients: dy/dv = scale h; dy/dc = scale; dy/db = scale v .* h .* (1 - h);
/// dy/dW = (dy/db) z^T; dy/dx_k = sum_i (dy/db)_i W_ik * 2 / (hi_k - lo_k).
#include <vector>

#include <Eigen/Core>

#include "qdecomp/random/rng.hpp"

namespace qdecomp::approx {

class SigmoidNetwork {
 public:
  SigmoidNetwork(Eigen::VectorXd lo, Eigen::VectorXd hi, int hidden, double scale, Rng& init);

  int inputs() const { return static_cast<int>(lo_.size()); }
  int hidden() const { return static_cast<int>(b_.size()); }
  int parameter_count() const { return hidden() * (inputs() + 2) + 1; }
  double scale() const { return scale_; }

  double value(const Eigen::VectorXd& x) const;
  /// y and dy/dx.
  double value_and_input_gradient(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const;
  /// dy/dtheta as one vector, in the order (W row-major, b, v, c).
  Eigen::VectorXd parameter_gradient(const Eigen::VectorXd& x) const;
  /// theta += step (same order as parameter_gradient).
  void add_to_parameters(const Eigen::VectorXd& step);
  /// The parameters as one vector (same order).
  Eigen::VectorXd parameters() const;

 private:
  Eigen::VectorXd scaled(const Eigen::VectorXd& x) const;
  Eigen::VectorXd lo_, hi_;
  Eigen::MatrixXd W_;
  Eigen::VectorXd b_, v_;
  double c_ = 0, scale_ = 1;
};

}  // namespace qdecomp::approx
