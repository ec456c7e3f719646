#include <catch2/catch.hpp>
#include <string>

#include "pendulum/model/params.hpp"

using namespace pendulum;

namespace {
std::string error_of(const Params& p) {
  try {
    validate(p);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("default parameters are the spec's and valid", "[params]") {
  Params p;
  REQUIRE_NOTHROW(validate(p));
  CHECK(p.mass == 65.0);
  CHECK(p.length == 1.1);
  CHECK(p.noise_amplitude == Approx(std::sqrt(40.0)).epsilon(1e-15));
  CHECK(p.filter_factor == 0.83);
  CHECK(p.theta_max == Approx(kPi / 8));
  CHECK(p.effective_inertia() == Approx(65.0 * 1.1 * 1.1));
  p.inertia = 70.0;
  CHECK(p.effective_inertia() == 70.0);
  CHECK(p.observation_dim() == 2);
  p.observe_torque = true;
  CHECK(p.observation_dim() == 3);
}

TEST_CASE("validation names the offending field", "[params]") {
  auto with = [](auto member, auto value) {
    Params p;
    p.*member = value;
    return error_of(p);
  };
  CHECK_THAT(with(&Params::mass, 0.0), Catch::Contains("'mass'"));
  CHECK_THAT(with(&Params::mass, -1.0), Catch::Contains("'mass'"));
  CHECK_THAT(with(&Params::length, 0.0), Catch::Contains("'length'"));
  CHECK_THAT(with(&Params::dt, 0.0), Catch::Contains("'dt'"));
  CHECK_THAT(with(&Params::dt, std::nan("")), Catch::Contains("'dt'"));
  CHECK_THAT(with(&Params::filter_factor, 0.0), Catch::Contains("'filter_factor'"));
  CHECK_THAT(with(&Params::filter_factor, 1.01), Catch::Contains("'filter_factor'"));
  CHECK(with(&Params::filter_factor, 1.0).empty());
  CHECK_THAT(with(&Params::noise_amplitude, -0.1), Catch::Contains("'noise_amplitude'"));
  CHECK(with(&Params::noise_amplitude, 0.0).empty());
  CHECK_THAT(with(&Params::max_steps, 0), Catch::Contains("'max_steps'"));
  CHECK_THAT(with(&Params::theta0_max, 1.0), Catch::Contains("'theta0_max'"));
  CHECK_THAT(with(&Params::tau_max, std::numeric_limits<double>::infinity()), Catch::Contains("'tau_max'"));
}

TEST_CASE("for_each_field lists every field once", "[params]") {
  int count = 0;
  bool saw_mass = false, saw_observe = false;
  for_each_field([&](const char* name, auto, const char* doc, const Range& range) {
    CHECK(range.lo <= range.hi);
    ++count;
    CHECK(std::string(doc).size() > 3);
    saw_mass |= std::string(name) == "mass";
    saw_observe |= std::string(name) == "observe_torque";
  });
  CHECK(count == 53);  // 39 of the one-axis model, 14 of the ML axis
  CHECK(saw_mass);
  CHECK(saw_observe);
}
