// Checkpoints. Each holder of training state lists the fields a resumed run needs once:
//
//   template <class Visitor> void visit(Visitor& v) { v("step", step_); v("rng_replay", rng_); ... }
//
// and the two visitors below walk that one list: Saver writes every field into a torch
// archive, Loader reads every field back. Saving and loading cannot drift apart, and a new
// field is one line. The free visit_* functions do the same for the core's types.
// This header includes torch: keep it out of files that do not need it.
#pragma once

#include <torch/torch.h>

#include <algorithm>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <stdexcept>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "pendulum/environment.hpp"
#include "pendulum/learning/n_step.hpp"
#include "pendulum/learning/prioritized_replay_buffer.hpp"
#include "pendulum/learning/replay_buffer.hpp"
#include "pendulum/model/state.hpp"
#include "pendulum/rng.hpp"

namespace trainer::checkpoint {

template <class T>
concept Scalar = std::is_arithmetic_v<T>;  // stored as an int64 or a double
template <class T>
concept Element = std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int64_t>;

// What the visitors take: a scalar; a std::vector (a copy is saved; loading resizes it); a
// std::span (saved in place, without a copy, so it must stay unchanged until save(); loading
// checks its length: for large fixed columns); a tensor (loading copies into it); a torch
// module (its parameters and buffers); an Rng (its whole stream state).
class Saver {
 public:
  static constexpr bool loads = false;

  template <Scalar T>
  void operator()(const std::string& key, const T& value) {
    if constexpr (std::is_floating_point_v<T>) {
      write_value(key, c10::IValue(static_cast<double>(value)));
    } else {
      write_value(key, c10::IValue(static_cast<std::int64_t>(value)));
    }
  }
  template <Element T, std::size_t N>
  void operator()(const std::string& key, std::span<T, N> values) {
    write_tensor(key, view(std::span<const T>(values)));
  }
  template <Element T>
  void operator()(const std::string& key, const std::vector<T>& values) {
    write_tensor(key, view(std::span<const T>(values)).clone());
  }
  void operator()(const std::string& key, const torch::Tensor& tensor) { write_tensor(key, tensor); }
  void operator()(const std::string& key, const torch::nn::Module& module);
  void operator()(const std::string& key, const pendulum::Rng& rng);

  // Writes the archive to path through a temporary file and a rename.
  void save(const std::filesystem::path& path);

 private:
  void write_value(const std::string& key, const c10::IValue& value);
  void write_tensor(const std::string& key, const torch::Tensor& tensor);
  template <class T>
  static torch::Tensor view(std::span<const T> values) {
    return torch::from_blob(const_cast<T*>(values.data()), {static_cast<std::int64_t>(values.size())},
                            c10::CppTypeToScalarType<T>::value);
  }

  torch::serialize::OutputArchive archive_;
};

class Loader {
 public:
  static constexpr bool loads = true;
  explicit Loader(const std::filesystem::path& path);

  template <Scalar T>
  void operator()(const std::string& key, T& value) {
    const c10::IValue v = read_value(key);
    if constexpr (std::is_floating_point_v<T>) {
      value = static_cast<T>(v.toDouble());
    } else if constexpr (std::is_same_v<T, bool>) {
      value = v.toInt() != 0;
    } else {
      value = static_cast<T>(v.toInt());
    }
  }
  template <Element T, std::size_t N>
  void operator()(const std::string& key, std::span<T, N> values) {
    const torch::Tensor t = read_tensor(key, c10::CppTypeToScalarType<T>::value);
    if (static_cast<std::size_t>(t.numel()) != values.size()) {
      throw std::runtime_error("checkpoint: bad size of " + key);
    }
    std::copy_n(t.data_ptr<T>(), values.size(), values.data());
  }
  template <Element T>
  void operator()(const std::string& key, std::vector<T>& values) {
    const torch::Tensor t = read_tensor(key, c10::CppTypeToScalarType<T>::value);
    values.assign(t.data_ptr<T>(), t.data_ptr<T>() + t.numel());
  }
  void operator()(const std::string& key, torch::Tensor& tensor);
  void operator()(const std::string& key, torch::nn::Module& module);
  void operator()(const std::string& key, pendulum::Rng& rng);

 private:
  c10::IValue read_value(const std::string& key);
  torch::Tensor read_tensor(const std::string& key, c10::ScalarType type);  // contiguous, of that type

  torch::serialize::InputArchive archive_;
};

// A value that is not one field of its holder: a Saver writes `value`; a Loader reads it and
// hands it to set.
template <class V, class T, class Set>
void derived(V& v, const std::string& key, T value, Set&& set) {
  v(key, value);
  if constexpr (V::loads) set(std::move(value));
}

// Every field of pendulum::State: the one place to extend when State gains a field.
template <class V>
void visit_state(V& v, const std::string& prefix, pendulum::State& s) {
  pendulum::for_each_state([&](const char* name, auto member, const char*) {
    auto& field = s.*member;
    if constexpr (std::is_same_v<std::decay_t<decltype(field)>, std::vector<pendulum::State>>) {
      // The ML axis's state: its count, then each entry's fields under prefix_name_i.
      std::int64_t count = static_cast<std::int64_t>(field.size());
      v(prefix + "_" + name + "_count", count);
      if constexpr (V::loads) field.resize(static_cast<std::size_t>(count));
      for (std::size_t i = 0; i < field.size(); ++i) visit_state(v, prefix + "_" + name + "_" + std::to_string(i), field[i]);
    } else {
      v(prefix + "_" + name, field);
    }
  });
}

// An environment: its state and its noise stream.
template <class V>
void visit_environment(V& v, const std::string& prefix, pendulum::Environment& env) {
  pendulum::State s = env.state();
  visit_state(v, prefix + "_state", s);
  if constexpr (V::loads) env.set_state(s);
  v(prefix + "_rng", env.rng());
}

// A replay buffer's columns (in place: they hold the capacity, whatever the fill) and counters.
template <class V>
void visit_storage(V& v, const std::string& prefix, pendulum::TransitionStorage& st) {
  st.for_each_column([&](const char* name, std::vector<float>& column, int) { v(prefix + "_" + name, std::span(column)); });
  std::int64_t size = static_cast<std::int64_t>(st.size()), position = static_cast<std::int64_t>(st.position());
  v(prefix + "_size", size);
  v(prefix + "_position", position);
  if constexpr (V::loads) st.set_counters(static_cast<std::size_t>(size), static_cast<std::size_t>(position));
}

// A prioritized buffer's priorities (its storage goes through visit_storage).
template <class V>
void visit_priorities(V& v, const std::string& prefix, pendulum::PrioritizedReplayBuffer& per) {
  std::vector<double> leaves(per.storage().size());
  for (std::size_t i = 0; i < leaves.size(); ++i) leaves[i] = per.tree().get(i);
  derived(v, prefix + "_leaves", std::move(leaves), [&](const std::vector<double>& x) {
    for (std::size_t i = 0; i < x.size(); ++i) per.restore_priority(i, x[i]);
  });
  derived(v, prefix + "_max_priority", per.max_priority(), [&](double p) { per.set_max_priority(p); });
}

// The transitions an n-step accumulator holds back, flattened.
std::vector<float> pack_transitions(const std::deque<pendulum::Transition>& transitions);
std::deque<pendulum::Transition> unpack_transitions(const std::vector<float>& flat, int obs_dim, int action_dim = 1);

template <class V>
void visit_n_step(V& v, const std::string& key, pendulum::NStepAccumulator& acc, int obs_dim, int action_dim = 1) {
  derived(v, key, pack_transitions(acc.pending()),
          [&](const std::vector<float>& flat) { acc.restore(unpack_transitions(flat, obs_dim, action_dim)); });
}

}  // namespace trainer::checkpoint
