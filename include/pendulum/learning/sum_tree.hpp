// A binary sum tree with a parallel min tree over fixed leaves: O(log n) update,
// prefix-sum search and minimum, for proportional prioritized replay (Schaul et al. 2016,
// appendix B.2.1; thesis section 3.3).
#pragma once

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace pendulum {

class SumTree {
 public:
  explicit SumTree(std::size_t leaves) : leaves_(leaves) {
    if (leaves == 0) throw std::invalid_argument("sum tree needs at least one leaf");
    width_ = 1;
    while (width_ < leaves) width_ *= 2;
    sum_.assign(2 * width_, 0.0);
    min_.assign(2 * width_, std::numeric_limits<double>::infinity());
  }

  std::size_t leaves() const { return leaves_; }
  double total() const { return sum_[1]; }
  // Smallest value among leaves that were set (infinity when none).
  double min() const { return min_[1]; }
  double get(std::size_t i) const { return sum_[width_ + i]; }

  void set(std::size_t i, double value) {
    if (i >= leaves_) throw std::out_of_range("sum tree leaf " + std::to_string(i) + " out of range");
    if (!(value >= 0.0) || value == std::numeric_limits<double>::infinity()) {
      throw std::invalid_argument("sum tree value must be finite and >= 0, got " + std::to_string(value));
    }
    std::size_t node = width_ + i;
    sum_[node] = value;
    min_[node] = value;
    for (node /= 2; node >= 1; node /= 2) {
      sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
      min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
    }
  }

  // The leaf i at which the running sum of leaves 0..i first exceeds mass, for
  // 0 <= mass < total(). Round-off at the edges never yields a zero-valued leaf.
  std::size_t find(double mass) const {
    std::size_t node = 1;
    while (node < width_) {
      const double left = sum_[2 * node];
      if (mass < left || sum_[2 * node + 1] <= 0.0) {
        node = 2 * node;
      } else {
        mass -= left;
        node = 2 * node + 1;
      }
    }
    return node - width_;
  }

 private:
  std::size_t leaves_, width_;
  std::vector<double> sum_, min_;
};

}  // namespace pendulum
