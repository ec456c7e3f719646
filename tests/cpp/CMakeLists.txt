find_package(Catch2 2 REQUIRED)  # Debian's catch2 (v2, header-only)
include(Catch)

add_executable(pendulum_tests
  test_main.cpp
  test_params.cpp
  test_rng.cpp
  test_dynamics.cpp
  test_torque.cpp
  test_signals.cpp
  test_model.cpp
  test_environment.cpp
  test_batch_environment.cpp
  test_replay_buffer.cpp
  test_sum_tree.cpp
  test_prioritized_replay_buffer.cpp
  test_mlp.cpp
  test_simulate.cpp)
target_link_libraries(pendulum_tests PRIVATE pendulum Catch2::Catch2)
catch_discover_tests(pendulum_tests)
