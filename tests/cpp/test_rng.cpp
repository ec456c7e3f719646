#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "pendulum/rng.hpp"

using namespace pendulum;

TEST_CASE("same seed gives the same stream, another seed another", "[rng]") {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.normal();
    REQUIRE(x == b.normal());
    differs |= x != c.normal();
  }
  CHECK(differs);
}

TEST_CASE("snapshot and restore continue the stream exactly", "[rng]") {
  Rng a(7);
  a.normal();  // leaves a spare normal cached
  const auto snap = a.snapshot();
  std::vector<double> first;
  for (int i = 0; i < 5; ++i) first.push_back(a.normal());
  Rng b(0);
  b.restore(snap);
  for (int i = 0; i < 5; ++i) CHECK(b.normal() == first[i]);
}

TEST_CASE("normal draws have mean 0 and variance 1", "[rng]") {
  Rng rng(1);
  const int n = 400000;
  double sum = 0, sum2 = 0, sum4 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
  }
  // Standard errors: mean 1/sqrt(n) = 0.0016, variance sqrt(2/n) = 0.0022; 5 sigma bounds.
  CHECK(std::abs(sum / n) < 0.008);
  CHECK(std::abs(sum2 / n - 1.0) < 0.011);
  CHECK(std::abs(sum4 / n - 3.0) < 0.1);  // Gaussian kurtosis
}

TEST_CASE("uniform and below stay in range and cover it", "[rng]") {
  Rng rng(3);
  std::vector<int> counts(10, 0);
  for (int i = 0; i < 100000; ++i) {
    const double u = rng.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    const auto k = rng.below(10);
    REQUIRE(k < 10);
    ++counts[k];
  }
  for (int c : counts) CHECK(std::abs(c - 10000) < 500);  // SD ~ 95
}
