#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "pendulum/rng.hpp"
#include "pendulum/model/torque.hpp"

using namespace pendulum;

TEST_CASE("controller torque clips the action", "[torque]") {
  Params p;
  const TorqueChannel ch(p);
  CHECK(ch.controller_torque(TorqueChannel::clip_action(0.5)) == 150.0);
  CHECK(ch.controller_torque(TorqueChannel::clip_action(3.0)) == 300.0);
  CHECK(ch.controller_torque(TorqueChannel::clip_action(-7.0)) == -300.0);
}

TEST_CASE("filter of pure noise: stationary variance and lag-1 autocorrelation", "[torque]") {
  // tau(t) = lambda*c*xi(t) + (1-lambda)*tau(t-1) is AR(1) with
  // var = lambda^2 c^2 / (1 - (1-lambda)^2) and rho(1) = 1 - lambda.
  for (double lambda : {0.83, 0.35}) {
    Params p;
    p.filter_factor = lambda;
    const TorqueChannel ch(p);
    Rng rng(2024);
    const int burn = 1000, n = 400000;
    std::vector<double> x;
    x.reserve(n);
    double tau = 0.0;
    for (int i = 0; i < burn + n; ++i) {
      tau = ch.applied_torque(0.0, rng.normal(), tau);
      if (i >= burn) x.push_back(tau);
    }
    double mean = 0;
    for (double v : x) mean += v;
    mean /= n;
    double var = 0, cov = 0;
    for (int i = 0; i < n; ++i) {
      var += (x[i] - mean) * (x[i] - mean);
      if (i > 0) cov += (x[i] - mean) * (x[i - 1] - mean);
    }
    var /= n;
    const double rho = cov / n / var;
    const double c = p.noise_amplitude, q = 1 - lambda;
    const double var_expected = lambda * lambda * c * c / (1 - q * q);
    INFO("lambda " << lambda << " var " << var << " expected " << var_expected << " rho " << rho);
    // Standard errors at n = 4e5: var < 0.4%, rho < 0.2%. Tolerances are about 5 sigma.
    CHECK(var == Approx(var_expected).epsilon(0.02));
    CHECK(rho == Approx(1 - lambda).margin(0.01));
  }
}

TEST_CASE("filter factor 1 passes the noisy torque through", "[torque]") {
  Params p;
  p.filter_factor = 1.0;
  const TorqueChannel ch(p);
  CHECK(ch.applied_torque(20.0, 0.5, 1000.0) == Approx(20.0 + p.noise_amplitude * 0.5));
}
