// The function approximators of the fishery learners (src/approx): the normalised Gaussian
// RBF network against its defining formula, gradients against central differences, and the
// sigmoid network's gradients and normalised step.
//
// Finite-difference tolerances. A central difference with step h has truncation error
// h^2/6 sup|f'''| and rounding error about 2 eps sup|f| / h. Below every input box is O(1)
// wide with kernel widths >= 1/8 and |weights| <= 1, so sup|f'''| <= O(1/sigma^3) ~ 1e3 and
// with h = 1e-6 both terms are below 1e-9; the tolerance 1e-6 (relative to max(1, |grad|))
// leaves a margin of 1000 while catching any wrong term of the chain rule (which is O(1)).
#include <catch2/catch.hpp>

#include <array>
#include <cmath>

#include "qdecomp/approx/mlp.hpp"
#include "qdecomp/approx/rbf.hpp"
#include "qdecomp/random/rng.hpp"

using namespace qdecomp;
using namespace qdecomp::approx;

namespace {

NormalizedRbf3 random_rbf(std::uint64_t seed, double width = 1.0) {
  NormalizedRbf3 net({RbfAxis{0, 2000, 9}, RbfAxis{0, 1, 9}, RbfAxis{0, 1, 25}}, width);
  Rng g(seed);
  for (int i = 0; i < net.size(); ++i) net.weights()[i] = 2 * uniform01(g) - 1;
  return net;
}

/// The kernels straight from the definition: exp(-sum_k d_k^2 / (2 sigma_k^2)), normalised.
double direct_value(const NormalizedRbf3& net, const std::array<double, 3>& x) {
  const auto& ax = net.axes();
  double num = 0, den = 0;
  for (int i = 0; i < ax[0].centres; ++i)
    for (int j = 0; j < ax[1].centres; ++j)
      for (int l = 0; l < ax[2].centres; ++l) {
        double e = 0;
        const int idx[3] = {i, j, l};
        for (int k = 0; k < 3; ++k) {
          const double h = (ax[k].hi - ax[k].lo) / (ax[k].centres - 1);
          const double xk = std::clamp(x[k], ax[k].lo, ax[k].hi);
          const double d = (xk - (ax[k].lo + idx[k] * h)) / (net.width() * h);
          e += d * d;
        }
        const double g = std::exp(-0.5 * e);
        num += g * net.weights()[net.index(i, j, l)];
        den += g;
      }
  return num / den;
}

}  // namespace

TEST_CASE("RBF features are the normalised Gaussian kernels", "[approx]") {
  const NormalizedRbf3 net = random_rbf(1);
  Rng g(2);
  for (int t = 0; t < 50; ++t) {
    const std::array<double, 3> x{uniform01(g) * 2200 - 100, uniform01(g) * 1.2 - 0.1,
                                  uniform01(g)};
    const Eigen::VectorXd phi = net.features(x);
    CHECK((phi.array() >= 0).all());
    // the recurrence adds at most ~2G ulps per kernel (rbf.cpp): 1e-12 is generous
    CHECK(phi.sum() == Approx(1).margin(1e-12));
    CHECK(net.value(x) == Approx(direct_value(net, x)).margin(1e-12));
    CHECK(net.value(x) == Approx(phi.dot(net.weights())).margin(1e-12));
    CHECK(net.slice(x[0]).value(x[1], x[2]) == Approx(net.value(x)).margin(1e-12));
    CHECK(phi.squaredNorm() == Approx(net.feature_norm2(x)).epsilon(1e-12));
  }
}

TEST_CASE("RBF gradients match central differences", "[approx]") {
  for (double width : {0.5, 1.0, 2.0}) {
    const NormalizedRbf3 net = random_rbf(3, width);
    Rng g(4);
    for (int t = 0; t < 30; ++t) {
      // strictly inside the box (the clamp has a kink at the faces)
      const std::array<double, 3> x{50 + uniform01(g) * 1900, 0.02 + uniform01(g) * 0.96,
                                    0.02 + uniform01(g) * 0.96};
      std::array<double, 3> grad;
      net.value_and_gradient(x, grad);
      const std::array<double, 3> scale{2000, 1, 1};
      for (int k = 0; k < 3; ++k) {
        const double h = 1e-6 * scale[k];
        auto xp = x, xm = x;
        xp[k] += h;
        xm[k] -= h;
        const double fd = (net.value(xp) - net.value(xm)) / (2 * h);
        CHECK(grad[k] * scale[k] ==
              Approx(fd * scale[k]).margin(1e-6 * std::max(1.0, std::abs(fd * scale[k]))));
      }
      double d1 = 0, d2 = 0;
      net.slice(x[0]).value_and_gradient(x[1], x[2], d1, d2);
      CHECK(d1 == Approx(grad[1]).margin(1e-12));
      CHECK(d2 == Approx(grad[2]).margin(1e-12));
    }
  }
}

TEST_CASE("RBF step moves the value at x by step * ||phi(x)||^2 and nowhere by more than step",
          "[approx]") {
  NormalizedRbf3 net = random_rbf(5);
  const NormalizedRbf3 before = net;
  const std::array<double, 3> x{700, 0.3, 0.6};
  const double step = 0.25;
  net.add_to_weights(x, step);
  CHECK(net.value(x) - before.value(x) == Approx(step * net.feature_norm2(x)).margin(1e-12));
  Rng g(6);
  for (int t = 0; t < 200; ++t) {
    const std::array<double, 3> y{uniform01(g) * 2000, uniform01(g), uniform01(g)};
    const double moved = net.value(y) - before.value(y);
    CHECK(moved >= -1e-12);
    CHECK(moved <= step + 1e-12);
  }
  const Eigen::MatrixXd centres = net.slice(700).centre_values();
  CHECK(centres(2, 7) == Approx(net.value({700, 2.0 / 8, 7.0 / 24})).margin(1e-12));
}

TEST_CASE("RBF slice values on a tensor grid equal the pointwise values", "[approx]") {
  // grid_values sums the G_1 G_2 = 225 products in another order than value(); each is a
  // convex combination of weights in [-1, 1] (features >= 0, summing to 1), so by the
  // standard dot-product bound the two differ by at most 2 * 234 * 2^-53 ~ 5.2e-14: 1e-13.
  // Both associations of the product are exercised (P < Q and P > Q).
  const NormalizedRbf3 net = random_rbf(9);
  const auto slice = net.slice(1234.5);
  for (const auto& [P, Q] : {std::pair{5, 37}, std::pair{40, 3}}) {
    Eigen::MatrixXd u1(9, P), u2(25, Q);
    for (int p = 0; p < P; ++p) net.axis_features(1, p / (P - 1.0), u1.col(p).data());
    for (int q = 0; q < Q; ++q) net.axis_features(2, 1.3 * q / (Q - 1.0), u2.col(q).data());
    const Eigen::MatrixXd g = slice.grid_values(u1, u2);
    REQUIRE(g.rows() == P);
    REQUIRE(g.cols() == Q);
    for (int p = 0; p < P; ++p)
      for (int q = 0; q < Q; ++q)
        CHECK(std::abs(g(p, q) - slice.value(p / (P - 1.0), 1.3 * q / (Q - 1.0))) <= 1e-13);
  }
  CHECK_THROWS(slice.grid_values(Eigen::MatrixXd(8, 2), Eigen::MatrixXd(25, 2)));
}

TEST_CASE("Sigmoid network gradients match central differences", "[approx]") {
  Eigen::VectorXd lo(4), hi(4);
  lo << 0, 0, 0, 0;
  hi << 2000, 1, 1, 1;
  Rng init(7);
  SigmoidNetwork net(lo, hi, 20, 1000, init);
  Rng g(8);
  for (int t = 0; t < 10; ++t) {
    Eigen::VectorXd x(4);
    x << uniform01(g) * 2000, uniform01(g), uniform01(g), uniform01(g);
    Eigen::VectorXd gx;
    const double y = net.value_and_input_gradient(x, gx);
    CHECK(y == Approx(net.value(x)).margin(1e-12 * 1000));
    for (int k = 0; k < 4; ++k) {
      const double h = 1e-6 * (hi[k] - lo[k]);
      Eigen::VectorXd xp = x, xm = x;
      xp[k] += h;
      xm[k] -= h;
      const double fd = (net.value(xp) - net.value(xm)) / (2 * h) * (hi[k] - lo[k]);
      CHECK(gx[k] * (hi[k] - lo[k]) == Approx(fd).margin(1e-6 * std::max(1000.0, std::abs(fd))));
    }
    const Eigen::VectorXd gp = net.parameter_gradient(x);
    for (int p = 0; p < net.parameter_count(); p += 7) {
      SigmoidNetwork plus = net, minus = net;
      Eigen::VectorXd e = Eigen::VectorXd::Zero(net.parameter_count());
      e[p] = 1e-6;
      plus.add_to_parameters(e);
      minus.add_to_parameters(-e);
      const double fd = (plus.value(x) - minus.value(x)) / 2e-6;
      CHECK(gp[p] == Approx(fd).margin(1e-6 * std::max(1000.0, std::abs(fd))));
    }
  }
}

TEST_CASE("A normalised LMS step moves the network's value at x by alpha delta to first order",
          "[approx]") {
  Eigen::VectorXd lo = Eigen::VectorXd::Zero(3), hi = Eigen::VectorXd::Ones(3);
  Rng init(9);
  SigmoidNetwork net(lo, hi, 100, 1, init);
  Eigen::VectorXd x(3);
  x << 0.2, 0.7, 0.4;
  const double target_move = 1e-4;  // alpha delta, small: the second-order term is O(1e-8)
  const Eigen::VectorXd gp = net.parameter_gradient(x);
  const double before = net.value(x);
  net.add_to_parameters(target_move / gp.squaredNorm() * gp);
  CHECK(net.value(x) - before == Approx(target_move).epsilon(1e-3));
  CHECK(net.parameters().size() == 100 * 5 + 1);
}

TEST_CASE("Footnote 4: a 9 x 9 x 25 grid has 2025 basis functions - and 9^11 is 3.1e10",
          "[approx][errata]") {
  // docs/errata.md E15: the paper prints "725 basis components on a 9 x 9 x 25 grid" and
  // "31 x 10^9 kernels" for a global learner with the same resolution.
  const NormalizedRbf3 net({RbfAxis{0, 2000, 9}, RbfAxis{0, 1, 9}, RbfAxis{0, 1, 25}});
  CHECK(net.size() == 2025);
  CHECK(net.size() != 725);
  std::int64_t nine_to_eleven = 1;
  for (int k = 0; k < 11; ++k) nine_to_eleven *= 9;  // f and 10 efforts, 9 centres each
  CHECK(nine_to_eleven == 31381059609);
  // with 25 centres on each effort axis instead the count would be 9 * 25^10, about 8.6e14
  CHECK(9.0 * std::pow(25.0, 10) > 8e14);
}
