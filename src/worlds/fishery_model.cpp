#include "qdecomp/worlds/fishery_model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <thread>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/option_names.hpp"

namespace qdecomp {
namespace {

std::vector<std::int64_t> stock_grid(const FisheryOptions& w, std::int64_t step) {
  const std::int64_t F = fishery_stock_bound(w);
  std::vector<std::int64_t> x;
  if (step == 0) {
    for (std::int64_t s = w.end_below; s <= F; ++s) x.push_back(s);
    return x;
  }
  x.push_back(w.end_below);
  std::int64_t first = w.initial_stock - ((w.initial_stock - w.end_below) / step) * step;
  for (std::int64_t s = first; s <= F; s += step)
    if (s > x.back()) x.push_back(s);
  if (x.back() < F) x.push_back(F);
  return x;
}

std::vector<std::vector<double>> effort_profiles(const FisheryOptions& w,
                                                 const std::vector<double>& levels,
                                                 FisheryActionSet set) {
  std::vector<std::vector<double>> out;
  const int L = static_cast<int>(levels.size()), n = w.boats;
  if (set == FisheryActionSet::joint) {
    long count = 1;
    for (int j = 0; j < n; ++j) count *= L;
    for (long index = 0; index < count; ++index) {
      std::vector<double> a(static_cast<std::size_t>(n));
      long rest = index;
      for (int j = 0; j < n; ++j, rest /= L) a[j] = levels[rest % L];
      out.push_back(std::move(a));
    }
    return out;
  }
  for (int k = 0; k < L; ++k) out.emplace_back(static_cast<std::size_t>(n), levels[k]);
  for (int j = 0; j < n; ++j)
    for (int k = 1; k < L; ++k) {
      std::vector<double> a(static_cast<std::size_t>(n), 0.0);
      a[j] = levels[k];
      out.push_back(std::move(a));
    }
  return out;
}

std::string profile_name(const std::vector<double>& a) {
  std::string s;
  for (std::size_t j = 0; j < a.size(); ++j) {
    if (j) s += '/';
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", a[j]);
    s += buf;
  }
  return s;
}

/// The action set `automatic` stands for: joint iff n <= 2.
FisheryActionSet resolved(FisheryActionSet set, const FisheryOptions& world) {
  if (set != FisheryActionSet::automatic) return set;
  return world.boats <= 2 ? FisheryActionSet::joint : FisheryActionSet::symmetric_and_single;
}

/// One row: sorted (next state, probability) and the mean reward per boat.
struct Row {
  std::vector<std::pair<int, double>> next;
  std::vector<double> reward;
  double tv = 0, overflow = 0, reward_error = 0;
};

/// A row's probabilities by next state, dense over the states and cleared as it is read, so
/// that only the touched range [lo, hi] is visited.
struct DenseRow {
  std::vector<double> p;
  int lo, hi;
  explicit DenseRow(int states) : p(static_cast<std::size_t>(states), 0.0), lo(states), hi(-1) {}
  void add(int state, double probability) {
    p[state] += probability;
    lo = std::min(lo, state);
    hi = std::max(hi, state);
  }
  /// Appends the positive entries, renormalised to sum 1 (sorted by state), clears, and
  /// returns the sum before renormalisation.
  double take(std::vector<std::pair<int, double>>& out) {
    double total = 0;
    for (int s = lo; s <= hi; ++s) total += p[s];
    for (int s = lo; s <= hi; ++s) {
      if (p[s] > 0) out.emplace_back(s, p[s] / total);
      p[s] = 0;
    }
    lo = static_cast<int>(p.size());
    hi = -1;
    return total;
  }
};

/// Key of a profile's law up to the symmetries of the season law (a permutation of the
/// boats leaves P(e | f, a) unchanged): the sorted efforts.
std::vector<double> law_key(std::vector<double> a) {
  std::sort(a.begin(), a.end());
  return a;
}

}  // namespace

const char* to_string(FisheryActionSet a) {
  switch (a) {
    case FisheryActionSet::automatic:
      return "automatic";
    case FisheryActionSet::joint:
      return "joint";
    case FisheryActionSet::symmetric_and_single:
      return "symmetric-and-single";
  }
  return "?";
}

int FisheryModelOptions::thread_count() const {
  return threads > 0 ? threads
                     : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void FisheryModelOptions::validate(const FisheryOptions& world) const {
  world.validate();
  if (effort_levels < 2 || effort_levels > 1001)
    throw InputError("fishery model: effort levels = " + std::to_string(effort_levels) +
                     " (must be in [2, 1001])");
  if (stock_step < 0)
    throw InputError("fishery model: stock step = " + std::to_string(stock_step) +
                     " (must be >= 0; 0 = every integer stock)");
  if (!(tail > 0 && tail <= 1e-6))
    throw InputError("fishery model: tail = " + std::to_string(tail) + " (must be in (0, 1e-6])");
  if (threads < 0) throw InputError("fishery model: threads must be >= 0");
  const bool joint = resolved(actions, world) == FisheryActionSet::joint;
  if (joint && world.boats >= 3)
    throw InputError(
        "fishery model: the joint effort grid needs n <= 2 boats (the season law "
        "is exact only there; use symmetric-and-single)");
  double actions_count =
      joint ? std::pow(static_cast<double>(effort_levels), world.boats)
            : static_cast<double>(effort_levels) + world.boats * (effort_levels - 1.0);
  const std::int64_t F = fishery_stock_bound(world);
  const double states =
      stock_step == 0
          ? static_cast<double>(F - world.end_below + 1)
          : static_cast<double>(F - world.end_below) / static_cast<double>(stock_step) + 3;
  if (actions_count * states > static_cast<double>(max_rows))
    throw InputError("fishery model: " + std::to_string(static_cast<long long>(states)) +
                     " stocks x " + std::to_string(static_cast<long long>(actions_count)) +
                     " effort profiles exceed max rows " + std::to_string(max_rows) + " (coarser " +
                     option_names().stock_step + " or fewer " + option_names().effort_levels + ")");
}

int FisheryModel::state_of(std::int64_t stock) const {
  auto it = std::lower_bound(stocks.begin() + 1, stocks.end(), stock);
  if (it == stocks.end() || *it != stock) return -1;
  return static_cast<int>(it - stocks.begin());
}

int FisheryModel::action_of(const std::vector<double>& efforts) const {
  for (std::size_t a = 0; a < profiles.size(); ++a)
    if (profiles[a] == efforts) return static_cast<int>(a);
  return -1;
}

double FisheryModel::interpolate(const std::vector<double>& v, double stock) const {
  if (stock < static_cast<double>(world.end_below)) return 0;
  auto it = std::lower_bound(stocks.begin() + 1, stocks.end(), stock,
                             [](std::int64_t x, double s) { return static_cast<double>(x) < s; });
  if (it == stocks.end()) return v.back();
  const auto k = static_cast<std::size_t>(it - stocks.begin());
  if (static_cast<double>(*it) == stock || k == 1) return v[k];
  const double x0 = static_cast<double>(stocks[k - 1]), x1 = static_cast<double>(stocks[k]);
  const double t = (stock - x0) / (x1 - x0);
  return (1 - t) * v[k - 1] + t * v[k];
}

namespace {

/// The model of fishery_model (policy = nullptr: every profile of m.profiles at every stock)
/// or of fishery_policy_model (one action per stock: the profile policy(stock)). m holds the
/// world, the options, the levels and (without a policy) the profiles.
FisheryModel build_model(FisheryModel m,
                         const std::function<std::vector<double>(std::int64_t)>* policy) {
  const FisheryOptions& world = m.world;
  const FisheryModelOptions& options = m.options;
  const auto start = std::chrono::steady_clock::now();
  const int L = options.effort_levels;
  const std::vector<std::int64_t> grid = stock_grid(world, options.stock_step);
  m.stocks.push_back(-1);
  m.stocks.insert(m.stocks.end(), grid.begin(), grid.end());
  const int S = static_cast<int>(m.stocks.size());
  const int n = world.boats;
  // the profiles of each state: all of m.profiles, or the policy's one
  std::vector<std::vector<std::vector<double>>> own;
  if (policy) {
    own.resize(static_cast<std::size_t>(S));
    for (int s = 1; s < S; ++s) {
      std::vector<double> a = (*policy)(m.stocks[s]);
      if (static_cast<int>(a.size()) != n)
        throw InputError("fishery policy model: " + std::to_string(a.size()) + " efforts for " +
                         std::to_string(n) + " boats at stock " + std::to_string(m.stocks[s]));
      for (double x : a)
        if (!(x >= 0 && x <= 1))
          throw InputError("fishery policy model: effort " + std::to_string(x) + " at stock " +
                           std::to_string(m.stocks[s]) + " (must be in [0, 1])");
      own[s].push_back(std::move(a));
    }
  }
  auto profiles_at = [&](int s) -> const std::vector<std::vector<double>>& {
    return policy ? own[s] : m.profiles;
  };
  const int A = policy ? 1 : static_cast<int>(m.profiles.size());

  // Adds probability p of reaching stock `next` to a row: to "ended" below end_below, else
  // split linearly between the grid stocks around it (see the file comment of the header).
  auto place = [&](std::int64_t next, DenseRow& row, double p) {
    if (next < world.end_below) {
      row.add(0, p);
      return;
    }
    auto it = std::lower_bound(grid.begin(), grid.end(), next);
    if (it == grid.end())
      throw std::logic_error("fishery_model: next stock " + std::to_string(next) +
                             " above the stock bound (fishery_stock_bound is not closed)");
    const int k = static_cast<int>(it - grid.begin()) + 1;  // state of *it
    if (*it == next) {
      row.add(k, p);
      return;
    }
    const double x0 = static_cast<double>(*(it - 1)), x1 = static_cast<double>(*it);
    const double t = (static_cast<double>(next) - x0) / (x1 - x0);
    row.add(k - 1, p * (1 - t));
    row.add(k, p * t);
  };

  // The transform size of the n = 2 laws: the widest law at the top stock (the widths grow
  // with the stock), rounded up to a power of two; a wider law falls back to the direct sum.
  std::int64_t transform_size = 0;
  const bool fourier = n == 2 && options.fourier_two_boat;
  if (fourier) {
    std::int64_t width = 1;
    if (!policy) {
      for (int k1 = 1; k1 < L; ++k1)
        for (int k2 = k1; k2 < L; ++k2)
          width =
              std::max(width, two_boat_law_width(grid.back(), world.efficiency * m.levels[k1],
                                                 world.efficiency * m.levels[k2], options.tail));
    } else {
      for (int s = 1; s < S; ++s) {
        const auto key = law_key(own[s][0]);
        if (key[0] > 0)
          width = std::max(width, two_boat_law_width(m.stocks[s], world.efficiency * key[0],
                                                     world.efficiency * key[1], options.tail));
      }
    }
    transform_size = 2;
    while (transform_size < width) transform_size *= 2;
  }

  auto build_state = [&](int s, std::vector<Row>& rows, TwoBoatLawTable* table) {
    const std::int64_t f = m.stocks[s];
    std::map<std::vector<double>, EscapementLaw> laws;
    std::map<double, ExpectedCatch> catches;  // per effort
    auto catch_at = [&](double effort) -> const ExpectedCatch& {
      auto c = catches.find(effort);
      if (c == catches.end())
        c = catches.emplace(effort, expected_catch(world, f, effort, options.tail)).first;
      return c->second;
    };
    if (!policy)
      for (int k = 0; k < L; ++k) catch_at(m.levels[k]);
    const auto& state_profiles = profiles_at(s);
    rows.assign(static_cast<std::size_t>(A), Row{});
    DenseRow acc(S);
    for (int a = 0; a < A; ++a) {
      const std::vector<double>& profile = state_profiles[a];
      const std::vector<double> key = law_key(profile);
      auto it = laws.find(key);
      if (it == laws.end()) {
        EscapementLaw law = table && key[0] > 0 ? table->law(f, world.efficiency * key[0],
                                                             world.efficiency * key[1])
                                                : escapement_law(world, f, key, options.tail);
        it = laws.emplace(key, std::move(law)).first;
      }
      const EscapementLaw& law = it->second;
      for (std::size_t i = 0; i < law.law.p.size(); ++i) {
        if (law.law.p[i] == 0) continue;
        const std::int64_t e = law.law.lo + static_cast<std::int64_t>(i);
        place(fishery_next_stock(world, f, e), acc, law.law.p[i]);
      }
      Row& row = rows[a];
      const double total = acc.take(row.next);
      row.tv = law.law.neglected + std::fabs(1 - total) + law.overflow_charge;
      row.overflow = law.overflow_charge;
      row.reward.resize(static_cast<std::size_t>(n));
      for (int j = 0; j < n; ++j) {
        const ExpectedCatch& c = catch_at(profile[j]);
        row.reward[j] = c.mean - world.effort_cost * profile[j] * profile[j];
        row.reward_error = std::max(row.reward_error, c.error);
      }
    }
  };

  std::vector<std::vector<Row>> all(static_cast<std::size_t>(S));
  const int threads = std::min(options.thread_count(), S);
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      try {
        std::unique_ptr<TwoBoatLawTable> table;
        if (fourier) table = std::make_unique<TwoBoatLawTable>(transform_size, options.tail);
        for (int s = 1 + t; s < S; s += threads) {
          if (table) {  // regions below the next stocks' binomial windows are not needed again
            const double f = static_cast<double>(m.stocks[s]);
            table->forget_below(static_cast<std::int64_t>(f / 2 - 20 * std::sqrt(f) - 10));
          }
          build_state(s, all[s], table.get());
        }
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);

  std::vector<std::string> boats;
  for (int j = 0; j < n; ++j) boats.push_back("boat" + std::to_string(j + 1));
  DecomposedMdpBuilder<double> b(S, A, boats);
  b.set_name("fishery").set_gamma(world.gamma);
  std::vector<std::string> state_names{"ended"};
  for (std::size_t i = 0; i < grid.size(); ++i) state_names.push_back(std::to_string(grid[i]));
  std::vector<std::string> action_names;
  if (policy)
    action_names.push_back("policy");
  else
    for (const auto& p : m.profiles) action_names.push_back(profile_name(p));
  b.set_state_names(std::move(state_names)).set_action_names(std::move(action_names));
  b.set_terminal(0);
  std::size_t entries = 0;
  for (const auto& rows : all)
    for (const auto& r : rows) entries += r.next.size();
  b.reserve(entries);
  for (int s = 1; s < S; ++s)
    for (int a = 0; a < A; ++a) {
      Row& r = all[s][a];
      for (const auto& [next, p] : r.next)
        b.add_transition(s, a, next, p, std::span<const double>(r.reward));
      m.law_error = std::max(m.law_error, r.tv);
      m.overflow_charge = std::max(m.overflow_charge, r.overflow);
      m.reward_error = std::max(m.reward_error, r.reward_error);
    }
  all.clear();
  m.mdp = b.build();
  if (policy) {
    m.profiles.assign(static_cast<std::size_t>(S), {});
    for (int s = 1; s < S; ++s) m.profiles[s] = own[s][0];
  }
  m.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

/// The model's world, options (actions resolved) and effort levels, validated.
FisheryModel model_frame(const FisheryOptions& world, const FisheryModelOptions& options) {
  options.validate(world);
  FisheryModel m;
  m.world = world;
  m.options = options;
  m.options.actions = resolved(options.actions, world);
  const int L = options.effort_levels;
  for (int k = 0; k < L; ++k) m.levels.push_back(static_cast<double>(k) / (L - 1));
  return m;
}

}  // namespace

std::vector<std::int64_t> fishery_stock_grid(const FisheryOptions& world, std::int64_t stock_step) {
  return stock_grid(world, stock_step);
}

FisheryModel fishery_model(const FisheryOptions& world, const FisheryModelOptions& options) {
  FisheryModel m = model_frame(world, options);
  m.profiles = effort_profiles(world, m.levels, m.options.actions);
  return build_model(std::move(m), nullptr);
}

FisheryModel fishery_policy_model(const FisheryOptions& world, const FisheryModelOptions& options,
                                  const std::function<std::vector<double>(std::int64_t)>& efforts) {
  FisheryModel m = model_frame(world, options);
  if (world.boats >= 3)
    throw InputError(
        "fishery policy model: the season law of an arbitrary effort profile is "
        "exact only for n <= 2 boats");
  return build_model(std::move(m), &efforts);
}

}  // namespace qdecomp
