// Mutable state of one environment (the "data" half of the model/state split).
#pragma once

namespace pendulum {

struct State {
  double theta = 0.0;  // lean angle from vertical, rad, positive forward
  double omega = 0.0;  // angular velocity, rad/s
  double tau = 0.0;    // filter state: applied torque of the previous step tau(t-1), N m
  int step = 0;        // steps since reset
};

}  // namespace pendulum
