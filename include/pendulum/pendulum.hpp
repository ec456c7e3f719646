// The whole core in one include.
#pragma once

#include "pendulum/batch_environment.hpp"
#include "pendulum/dynamics.hpp"
#include "pendulum/environment.hpp"
#include "pendulum/mlp.hpp"
#include "pendulum/model.hpp"
#include "pendulum/params.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/prioritized_replay_buffer.hpp"
#include "pendulum/replay_buffer.hpp"
#include "pendulum/rng.hpp"
#include "pendulum/signals.hpp"
#include "pendulum/simulate.hpp"
#include "pendulum/state.hpp"
#include "pendulum/sum_tree.hpp"
#include "pendulum/torque.hpp"
