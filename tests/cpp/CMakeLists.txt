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
  test_mlp_file.cpp
  test_n_step.cpp
  test_simulate.cpp
  test_sensor.cpp
  test_vision_tremor.cpp
  test_context.cpp
  test_two_axes.cpp)
target_link_libraries(pendulum_tests PRIVATE pendulum Catch2::Catch2)
catch_discover_tests(pendulum_tests)

if(PENDULUM_BUILD_TRAINER)
  # Config parsing: no torch.
  add_executable(trainer_config_tests test_main.cpp test_config.cpp)
  target_link_libraries(trainer_config_tests PRIVATE trainer_config Catch2::Catch2)
  target_compile_definitions(trainer_config_tests PRIVATE PENDULUM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
  catch_discover_tests(trainer_config_tests)

  # libtorch against the core's Eigen MLP; hand-derived gradients; checkpoints.
  add_executable(trainer_torch_tests test_main.cpp test_actor_export.cpp test_backprop.cpp test_linear_start.cpp test_checkpoint.cpp)
  target_link_libraries(trainer_torch_tests PRIVATE trainer_torch Catch2::Catch2)
  set_target_properties(trainer_torch_tests PROPERTIES BUILD_RPATH "${PENDULUM_TORCH_RPATH}")
  catch_discover_tests(trainer_torch_tests)

  # The train executable end to end is tested by pytest (tests/trainer), with the Python package.
endif()
