#include "qdecomp/approx/mlp.hpp"

#include <cmath>
#include <stdexcept>

namespace qdecomp::approx {

SigmoidNetwork::SigmoidNetwork(Eigen::VectorXd lo, Eigen::VectorXd hi, int hidden, double scale,
                               Rng& init)
    : lo_(std::move(lo)), hi_(std::move(hi)), scale_(scale) {
  if (lo_.size() < 1 || lo_.size() != hi_.size() || !((hi_ - lo_).array() > 0).all())
    throw std::invalid_argument("SigmoidNetwork: need lo < hi in every input");
  if (hidden < 1) throw std::invalid_argument("SigmoidNetwork: hidden units must be >= 1");
  if (!(scale > 0) || !std::isfinite(scale))
    throw std::invalid_argument("SigmoidNetwork: scale must be finite and > 0");
  const int d = inputs();
  W_.resize(hidden, d);
  b_ = Eigen::VectorXd::Zero(hidden);
  v_.resize(hidden);
  const double r1 = std::sqrt(6.0 / (d + hidden)), r2 = std::sqrt(6.0 / (hidden + 1));
  for (int i = 0; i < hidden; ++i)
    for (int k = 0; k < d; ++k) W_(i, k) = (2 * uniform01(init) - 1) * r1;
  for (int i = 0; i < hidden; ++i) v_[i] = (2 * uniform01(init) - 1) * r2;
}

Eigen::VectorXd SigmoidNetwork::scaled(const Eigen::VectorXd& x) const {
  if (x.size() != lo_.size()) throw std::invalid_argument("SigmoidNetwork: wrong input size");
  return ((x - lo_).array() / (hi_ - lo_).array() * 2 - 1).matrix();
}

namespace {
Eigen::VectorXd sigmoid(const Eigen::VectorXd& t) {
  return (1 / (1 + (-t.array()).exp())).matrix();
}
}  // namespace

double SigmoidNetwork::value(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd h = sigmoid(W_ * scaled(x) + b_);
  return scale_ * (v_.dot(h) + c_);
}

double SigmoidNetwork::value_and_input_gradient(const Eigen::VectorXd& x,
                                                Eigen::VectorXd& grad) const {
  const Eigen::VectorXd h = sigmoid(W_ * scaled(x) + b_);
  const Eigen::VectorXd db = scale_ * (v_.array() * h.array() * (1 - h.array())).matrix();
  grad = ((W_.transpose() * db).array() * 2 / (hi_ - lo_).array()).matrix();
  return scale_ * (v_.dot(h) + c_);
}

Eigen::VectorXd SigmoidNetwork::parameter_gradient(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd z = scaled(x);
  const Eigen::VectorXd h = sigmoid(W_ * z + b_);
  const Eigen::VectorXd db = scale_ * (v_.array() * h.array() * (1 - h.array())).matrix();
  const int H = hidden(), d = inputs();
  Eigen::VectorXd g(parameter_count());
  for (int i = 0; i < H; ++i)
    for (int k = 0; k < d; ++k) g[i * d + k] = db[i] * z[k];
  g.segment(H * d, H) = db;
  g.segment(H * d + H, H) = scale_ * h;
  g[H * d + 2 * H] = scale_;
  return g;
}

void SigmoidNetwork::add_to_parameters(const Eigen::VectorXd& step) {
  const int H = hidden(), d = inputs();
  if (step.size() != parameter_count())
    throw std::invalid_argument("SigmoidNetwork: wrong step size");
  for (int i = 0; i < H; ++i)
    for (int k = 0; k < d; ++k) W_(i, k) += step[i * d + k];
  b_ += step.segment(H * d, H);
  v_ += step.segment(H * d + H, H);
  c_ += step[H * d + 2 * H];
}

Eigen::VectorXd SigmoidNetwork::parameters() const {
  const int H = hidden(), d = inputs();
  Eigen::VectorXd p(parameter_count());
  for (int i = 0; i < H; ++i)
    for (int k = 0; k < d; ++k) p[i * d + k] = W_(i, k);
  p.segment(H * d, H) = b_;
  p.segment(H * d + H, H) = v_;
  p[H * d + 2 * H] = c_;
  return p;
}

}  // namespace qdecomp::approx
