#include <catch2/catch.hpp>

#include "pendulum/learning/sum_tree.hpp"

using namespace pendulum;

TEST_CASE("sum tree totals, minimum and prefix search", "[sum_tree]") {
  SumTree tree(5);  // not a power of two
  const double v[5] = {1.0, 0.0, 3.0, 0.5, 2.5};
  for (int i = 0; i < 5; ++i) tree.set(i, v[i]);
  CHECK(tree.total() == Approx(7.0));
  CHECK(tree.min() == 0.0);
  CHECK(tree.find(0.0) == 0);
  CHECK(tree.find(0.999) == 0);
  CHECK(tree.find(1.0) == 2);  // leaf 1 has zero mass and is skipped
  CHECK(tree.find(3.999) == 2);
  CHECK(tree.find(4.0) == 3);
  CHECK(tree.find(4.5) == 4);
  CHECK(tree.find(6.9999) == 4);
  tree.set(1, 4.0);
  CHECK(tree.total() == Approx(11.0));
  CHECK(tree.min() == 0.5);
  CHECK(tree.find(1.5) == 1);
  CHECK_THROWS(tree.set(5, 1.0));
  CHECK_THROWS(tree.set(0, -1.0));
}

TEST_CASE("prefix search never lands on an empty leaf", "[sum_tree]") {
  SumTree tree(3);
  tree.set(0, 0.3);
  tree.set(1, 0.3);
  // leaf 2 never set: search up to the total must stay within 0..1
  CHECK(tree.find(0.6) == 1);
  CHECK(tree.find(0.6 + 1e-9) == 1);
}
