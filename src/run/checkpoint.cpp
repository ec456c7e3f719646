#include "run/checkpoint.hpp"

#include <cstring>

#include "run/atomic_file.hpp"

namespace fs = std::filesystem;

namespace trainer::checkpoint {

// ---- Saver ------------------------------------------------------------------------------

void Saver::write_value(const std::string& key, const c10::IValue& value) { archive_.write(key, value); }

void Saver::write_tensor(const std::string& key, const torch::Tensor& tensor) { archive_.write(key, tensor); }

void Saver::operator()(const std::string& key, const torch::nn::Module& module) {
  torch::serialize::OutputArchive sub;
  module.save(sub);
  archive_.write(key, sub);
}

// The four state words, the cached Box-Muller flag and the cached normal's bits.
void Saver::operator()(const std::string& key, const pendulum::Rng& rng) {
  const auto s = rng.snapshot();
  std::vector<std::int64_t> words(s.words.begin(), s.words.end());
  std::int64_t spare_bits;
  std::memcpy(&spare_bits, &s.spare, sizeof spare_bits);
  words.push_back(s.has_spare);
  words.push_back(spare_bits);
  (*this)(key, words);
}

void Saver::save(const fs::path& path) {
  replace_atomically(path, [&](const fs::path& tmp) { archive_.save_to(tmp.string()); });
}

// ---- Loader -----------------------------------------------------------------------------

Loader::Loader(const fs::path& path) { archive_.load_from(path.string()); }

c10::IValue Loader::read_value(const std::string& key) {
  c10::IValue v;
  archive_.read(key, v);
  return v;
}

// A fresh tensor for every read: the archive cannot read into one that holds loaded storage.
torch::Tensor Loader::read_tensor(const std::string& key, c10::ScalarType type) {
  torch::Tensor t;
  archive_.read(key, t);
  if (t.scalar_type() != type) throw std::runtime_error("checkpoint: wrong type of " + key);
  return t.contiguous();
}

void Loader::operator()(const std::string& key, torch::Tensor& tensor) {
  torch::Tensor t;
  archive_.read(key, t);
  torch::NoGradGuard no_grad;
  tensor.copy_(t);
}

void Loader::operator()(const std::string& key, torch::nn::Module& module) {
  torch::serialize::InputArchive sub;
  archive_.read(key, sub);
  module.load(sub);
}

void Loader::operator()(const std::string& key, pendulum::Rng& rng) {
  std::vector<std::int64_t> w;
  (*this)(key, w);
  if (w.size() != 6) throw std::runtime_error("checkpoint: bad size of " + key);
  pendulum::Rng::Snapshot s{};
  for (int i = 0; i < 4; ++i) s.words[i] = static_cast<std::uint64_t>(w[i]);
  s.has_spare = w[4] != 0;
  std::memcpy(&s.spare, &w[5], sizeof s.spare);
  rng.restore(s);
}

// ---- the core's types -------------------------------------------------------------------

// Per transition: obs, action, reward, next_obs, terminated, truncated (the discount is set
// when a transition leaves the queue).
std::vector<float> pack_transitions(const std::deque<pendulum::Transition>& transitions) {
  std::vector<float> flat;
  for (const auto& p : transitions) {
    flat.insert(flat.end(), p.obs.begin(), p.obs.end());
    flat.insert(flat.end(), p.action.begin(), p.action.end());
    flat.push_back(p.reward);
    flat.insert(flat.end(), p.next_obs.begin(), p.next_obs.end());
    flat.push_back(p.terminated);
    flat.push_back(p.truncated);
  }
  return flat;
}

std::deque<pendulum::Transition> unpack_transitions(const std::vector<float>& flat, int obs_dim, int action_dim) {
  const std::size_t stride = 2 * static_cast<std::size_t>(obs_dim) + 3 + static_cast<std::size_t>(action_dim);
  if (flat.size() % stride != 0) throw std::runtime_error("checkpoint: bad size of the n-step queue");
  std::deque<pendulum::Transition> out;
  for (const float* p = flat.data(); p != flat.data() + flat.size();) {
    pendulum::Transition x;
    x.obs.assign(p, p + obs_dim);
    p += obs_dim;
    x.action.assign(p, p + action_dim);
    p += action_dim;
    x.reward = *p++;
    x.next_obs.assign(p, p + obs_dim);
    p += obs_dim;
    x.terminated = *p++ != 0.0f;
    x.truncated = *p++ != 0.0f;
    out.push_back(std::move(x));
  }
  return out;
}

}  // namespace trainer::checkpoint
