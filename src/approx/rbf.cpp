#include "qdecomp/approx/rbf.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace qdecomp::approx {
namespace {
constexpr int kMaxCentres = 64;  // per axis (stack buffers)
}

NormalizedRbf3::NormalizedRbf3(std::array<RbfAxis, 3> axes, double width, double initial_weight)
    : axes_(axes), width_(width) {
  if (!(width > 0) || !std::isfinite(width))
    throw std::invalid_argument("NormalizedRbf3: width must be finite and > 0");
  int n = 1;
  for (int k = 0; k < 3; ++k) {
    const RbfAxis& a = axes_[k];
    if (a.centres < 2 || a.centres > kMaxCentres || !(a.hi > a.lo))
      throw std::invalid_argument("NormalizedRbf3: axis " + std::to_string(k) +
                                  " needs 2..64 centres and lo < hi");
    spacing_[k] = (a.hi - a.lo) / (a.centres - 1);
    const double sigma = width * spacing_[k];
    inv_sigma2_[k] = 1 / (sigma * sigma);
    step_ratio_[k] = std::exp(-spacing_[k] * spacing_[k] * inv_sigma2_[k]);
    n *= a.centres;
  }
  weights_ = Eigen::VectorXd::Constant(n, initial_weight);
  for (int k = 0; k < 3; ++k) {
    const int G = axes_[k].centres;
    centre_features_[k].resize(G, G);
    for (int j = 0; j < G; ++j)
      axis_features(k, axes_[k].lo + j * spacing_[k], centre_features_[k].col(j).data());
  }
}

void NormalizedRbf3::axis_features(int k, double x, double* u, double* du) const {
  const RbfAxis& a = axes_[k];
  x = std::clamp(x, a.lo, a.hi);
  // g_i relative to the nearest centre k's kernel (which is then exp(0) = 1, so the sum never
  // underflows), by the exact recurrence for evenly spaced centres: with d_i = x - c_i,
  //   g_{i+1} / g_i = exp((2 h d_i - h^2) / (2 sigma^2)), and that ratio is multiplied by
  //   q = exp(-h^2 / sigma^2) at each further step (downwards likewise with -d_i).
  // Three exp calls per axis instead of G; the products add at most ~2G ulps of relative
  // rounding error to each kernel.
  const double h = spacing_[k], s2 = inv_sigma2_[k];
  const int G = a.centres;
  const int nearest = std::clamp(static_cast<int>(std::lround((x - a.lo) / h)), 0, G - 1);
  const double dk = x - (a.lo + nearest * h);
  const double q = step_ratio_[k];
  u[nearest] = 1;
  double ratio = std::exp((2 * h * dk - h * h) * 0.5 * s2), g = 1;
  for (int i = nearest + 1; i < G; ++i, ratio *= q) u[i] = g *= ratio;
  ratio = std::exp((-2 * h * dk - h * h) * 0.5 * s2);
  g = 1;
  for (int i = nearest - 1; i >= 0; --i, ratio *= q) u[i] = g *= ratio;
  double sum = 0;
  for (int i = 0; i < G; ++i) sum += u[i];
  const double inv = 1 / sum;
  if (!du) {
    for (int i = 0; i < G; ++i) u[i] *= inv;
    return;
  }
  // at a clamped coordinate this is the derivative from inside the box (see the header);
  // v_i = -(x - c_i) / sigma^2 once per centre
  double v[kMaxCentres], mean_v = 0;
  for (int i = 0; i < G; ++i) {
    u[i] *= inv;
    v[i] = -(x - (a.lo + i * h)) * s2;
    mean_v += u[i] * v[i];
  }
  for (int i = 0; i < G; ++i) du[i] = u[i] * (v[i] - mean_v);
}

double NormalizedRbf3::value(const std::array<double, 3>& x) const {
  std::array<double, 3> g;
  return value_and_gradient(x, g);
}

double NormalizedRbf3::value_and_gradient(const std::array<double, 3>& x,
                                          std::array<double, 3>& grad) const {
  double u0[kMaxCentres], d0[kMaxCentres];
  axis_features(0, x[0], u0, d0);
  // Q and dQ/dx_0 are the slices contracted with u_0 and with du_0
  Slice s, ds;
  s.net_ = ds.net_ = this;
  const int G0 = axes_[0].centres, G12 = axes_[1].centres * axes_[2].centres;
  s.contracted_.assign(static_cast<std::size_t>(G12), 0.0);
  ds.contracted_.assign(static_cast<std::size_t>(G12), 0.0);
  for (int i = 0; i < G0; ++i) {
    const double* w = weights_.data() + static_cast<std::ptrdiff_t>(i) * G12;
    for (int t = 0; t < G12; ++t) {
      s.contracted_[t] += u0[i] * w[t];
      ds.contracted_[t] += d0[i] * w[t];
    }
  }
  const double q = s.value_and_gradient(x[1], x[2], grad[1], grad[2]);
  grad[0] = ds.value(x[1], x[2]);
  return q;
}

Eigen::VectorXd NormalizedRbf3::features(const std::array<double, 3>& x) const {
  double u[3][kMaxCentres];
  for (int k = 0; k < 3; ++k) axis_features(k, x[k], u[k]);
  Eigen::VectorXd phi(size());
  for (int i = 0; i < axes_[0].centres; ++i)
    for (int j = 0; j < axes_[1].centres; ++j)
      for (int l = 0; l < axes_[2].centres; ++l) phi[index(i, j, l)] = u[0][i] * u[1][j] * u[2][l];
  return phi;
}

double NormalizedRbf3::feature_norm2(const std::array<double, 3>& x) const {
  double u[kMaxCentres], n2 = 1;
  for (int k = 0; k < 3; ++k) {
    axis_features(k, x[k], u);
    double s = 0;
    for (int i = 0; i < axes_[k].centres; ++i) s += u[i] * u[i];
    n2 *= s;
  }
  return n2;
}

void NormalizedRbf3::add_to_weights(const std::array<double, 3>& x, double step) {
  double u[3][kMaxCentres];
  for (int k = 0; k < 3; ++k) axis_features(k, x[k], u[k]);
  for (int i = 0; i < axes_[0].centres; ++i)
    for (int j = 0; j < axes_[1].centres; ++j) {
      const double sij = step * u[0][i] * u[1][j];
      double* w = weights_.data() + index(i, j, 0);
      for (int l = 0; l < axes_[2].centres; ++l) w[l] += sij * u[2][l];
    }
}

NormalizedRbf3::Slice NormalizedRbf3::slice(double x0) const {
  double u0[kMaxCentres];
  axis_features(0, x0, u0);
  Slice s;
  s.net_ = this;
  const int G0 = axes_[0].centres, G12 = axes_[1].centres * axes_[2].centres;
  s.contracted_.assign(static_cast<std::size_t>(G12), 0.0);
  for (int i = 0; i < G0; ++i) {
    const double* w = weights_.data() + static_cast<std::ptrdiff_t>(i) * G12;
    for (int t = 0; t < G12; ++t) s.contracted_[t] += u0[i] * w[t];
  }
  return s;
}

Eigen::MatrixXd NormalizedRbf3::Slice::grid_values(const Eigen::MatrixXd& u1,
                                                   const Eigen::MatrixXd& u2) const {
  const int G1 = net_->axes_[1].centres, G2 = net_->axes_[2].centres;
  if (u1.rows() != G1 || u2.rows() != G2)
    throw std::invalid_argument("NormalizedRbf3::Slice::grid_values: feature rows != centres");
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> W(
      contracted_.data(), G1, G2);
  const Eigen::Index P = u1.cols(), Q = u2.cols();
  if (P * G2 * (G1 + Q) <= G1 * Q * (G2 + P)) return (u1.transpose() * W).eval() * u2;
  return u1.transpose() * (W * u2).eval();
}

Eigen::MatrixXd NormalizedRbf3::Slice::centre_values() const {
  return grid_values(net_->centre_features_[1], net_->centre_features_[2]);
}

double NormalizedRbf3::Slice::value(double x1, double x2) const {
  double u1[kMaxCentres], u2[kMaxCentres];
  net_->axis_features(1, x1, u1);
  net_->axis_features(2, x2, u2);
  return value_from_features(u1, u2);
}

double NormalizedRbf3::Slice::value_from_features(const double* u1, const double* u2) const {
  const int G1 = net_->axes_[1].centres, G2 = net_->axes_[2].centres;
  double q = 0;
  for (int j = 0; j < G1; ++j) {
    const double* row = contracted_.data() + static_cast<std::ptrdiff_t>(j) * G2;
    double cb = 0;
    for (int l = 0; l < G2; ++l) cb += row[l] * u2[l];
    q += u1[j] * cb;
  }
  return q;
}

double NormalizedRbf3::Slice::value_and_gradient(double x1, double x2, double& d1,
                                                 double& d2) const {
  double u1[kMaxCentres], u2[kMaxCentres], g1[kMaxCentres], g2[kMaxCentres];
  net_->axis_features(1, x1, u1, g1);
  net_->axis_features(2, x2, u2, g2);
  const int G1 = net_->axes_[1].centres, G2 = net_->axes_[2].centres;
  double q = 0;
  d1 = d2 = 0;
  for (int j = 0; j < G1; ++j) {
    const double* row = contracted_.data() + static_cast<std::ptrdiff_t>(j) * G2;
    double cb = 0, cdb = 0;
    for (int l = 0; l < G2; ++l) {
      cb += row[l] * u2[l];
      cdb += row[l] * g2[l];
    }
    q += u1[j] * cb;
    d1 += g1[j] * cb;
    d2 += u1[j] * cdb;
  }
  return q;
}

}  // namespace qdecomp::approx
