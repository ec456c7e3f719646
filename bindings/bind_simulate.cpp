// Closed-loop simulation: open-loop actions, a trained actor or the classical controller;
// the returned dict's columns come from for_each_column.
#include <pybind11/stl.h>

#include "common.hpp"
#include "pendulum/learning/mlp.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/simulate.hpp"

namespace pendulum_bindings {

using namespace pendulum;

namespace {

// The columns of for_each_column on the model's axes.
py::dict trajectory_dict(const Trajectory& tr, int axes) {
  py::dict d;
  const std::size_t n = tr.size();
  for_each_column([&](const char* name, int axis, const char*, const char*, auto value) {
    if (axis >= axes) return;
    std::vector<double> column(n);
    for (std::size_t k = 0; k < n; ++k) column[k] = value(tr.rows[k]);
    d[name] = into_numpy(std::move(column));
  });
  d["terminated"] = tr.terminated;
  return d;
}

// Runs `policy` on a validated model from the given or drawn initial state.
template <class Policy>
py::dict run_simulation(const Params& p, Policy&& policy, int n_steps, std::uint64_t seed, py::object xi,
                        py::object theta0, py::object omega0, bool stop_on_fall) {
  const Model model(p);
  if (n_steps < 0) throw py::value_error("n_steps must be >= 0, got " + std::to_string(n_steps));
  Rng rng(seed);
  State initial = model.initial_state(rng);
  if (!theta0.is_none() || !omega0.is_none()) {
    const double theta = theta0.is_none() ? initial.theta : theta0.cast<double>();
    const double omega = omega0.is_none() ? initial.omega : omega0.cast<double>();
    if (!std::isfinite(theta) || !std::isfinite(omega)) throw py::value_error("theta0 and omega0 must be finite");
    model.place(initial, theta, omega);  // the delay line starts at the given state
  }
  DoubleArray noise;
  const double* noise_ptr = nullptr;
  if (!xi.is_none()) {
    noise = checked_matrix(xi, n_steps, model.noise_dim(), "xi");
    noise_ptr = noise.data();
  }
  // One workspace per thread: a fresh 60 s trajectory (0.5 MB) would come from mmap and be
  // page-faulted in on every call, which cost a third of the time of a short simulation.
  thread_local Trajectory workspace;
  {
    py::gil_scoped_release release;
    simulate_into(workspace, model, policy, n_steps, std::move(initial), rng, noise_ptr, stop_on_fall);
  }
  py::dict out = trajectory_dict(workspace, model.axes());
  if (workspace.rows.capacity() > 100000) std::vector<TrajectoryRow>().swap(workspace.rows);  // keep at most ~10 MB
  return out;
}

}  // namespace

void bind_simulate(py::module_& m) {
  m.def("column_fields", [] {
    py::list out;
    for_each_column([&](const char* name, int axis, const char* unit, const char* doc, auto) {
      out.append(py::make_tuple(name, unit, doc, axis));
    });
    return out;
  }, "[(name, unit, description, axis)] of every trajectory column, in order: axis 0 (AP) or 1 (ML), -1 for "
     "the whole model's (a model gives the columns of axis < Params.axes).");

  const char* sim_doc =
      "Run a trajectory in C++; returns a dict of float64 arrays (column_fields()) and 'terminated'. The "
      "initial state is drawn from the reset distribution with `seed` (then overridden by theta0/omega0), "
      "and the noise continues that stream unless `xi` gives it: shape (n_steps, noise_dim), or (n_steps,) "
      "when noise_dim is 1.";
  m.def("simulate_actions",
        [](const Params& p, py::handle actions, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          const int m = p.action_dim();
          const DoubleArray a = checked_matrix(actions, -1, m, "actions");
          ActionSequencePolicy policy{a.data(), static_cast<std::size_t>(a.shape(0)), m};
          return run_simulation(p, policy, static_cast<int>(a.shape(0)), seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("actions"), py::arg("seed") = 0, py::arg("xi") = py::none(),
        py::arg("theta0") = py::none(), py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true, sim_doc);
  m.def("simulate_mlp",
        [](const Params& p, const Mlp& net, int n_steps, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          if (net.input_dim() != p.observation_dim()) {
            throw py::value_error("policy takes " + std::to_string(net.input_dim()) +
                                  " inputs but the observation has " + std::to_string(p.observation_dim()));
          }
          if (net.output_dim() != p.action_dim()) {
            throw py::value_error("policy gives " + std::to_string(net.output_dim()) + " outputs but the model takes " +
                                  std::to_string(p.action_dim()) + " actions");
          }
          Mlp local = net;  // private workspace: the GIL is released while it runs
          return run_simulation(p, MlpPolicy{&local}, n_steps, seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("mlp"), py::arg("n_steps"), py::arg("seed") = 0, py::arg("xi") = py::none(),
        py::arg("theta0") = py::none(), py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true, sim_doc);
  m.def("simulate_context",
        [](const Params& p, const Mlp& net, std::vector<double> inputs, int n_steps, std::uint64_t seed, py::object xi,
           py::object theta0, py::object omega0, bool stop_on_fall) {
          if (net.input_dim() != p.observation_dim() + static_cast<int>(inputs.size())) {
            throw py::value_error("policy takes " + std::to_string(net.input_dim()) + " inputs but the observation has " +
                                  std::to_string(p.observation_dim()) + " and the context " +
                                  std::to_string(inputs.size()));
          }
          if (net.output_dim() != p.action_dim()) {
            throw py::value_error("policy gives " + std::to_string(net.output_dim()) + " outputs but the model takes " +
                                  std::to_string(p.action_dim()) + " actions");
          }
          Mlp local = net;  // private workspace: the GIL is released while it runs
          return run_simulation(p, ContextPolicy(&local, std::move(inputs)), n_steps, seed, xi, theta0, omega0,
                                stop_on_fall);
        },
        py::arg("params"), py::arg("mlp"), py::arg("inputs"), py::arg("n_steps"), py::arg("seed") = 0,
        py::arg("xi") = py::none(), py::arg("theta0") = py::none(), py::arg("omega0") = py::none(),
        py::arg("stop_on_fall") = true,
        std::string(sim_doc).append(" A context policy: the actor sees the observation, then `inputs` (the "
                                    "context's normalised values, Context.inputs).").c_str());
  m.def("simulate_linear",
        [](const Params& p, py::handle F, py::handle E, py::handle H, py::handle D, py::handle Z, int n_steps,
           std::uint64_t seed, py::object xi, py::object theta0, py::object omega0, bool stop_on_fall) {
          const DoubleArray d = checked_matrix(D, p.action_dim(), p.observation_dim(), "D");
          const DoubleArray f = DoubleArray::ensure(F);
          if (!f || f.ndim() != 2 || f.shape(0) != f.shape(1)) {
            throw py::value_error("F must be a square matrix (n, n), got " + (f ? shape_text(f) : std::string("no array")));
          }
          check_finite(f, "F");
          const py::ssize_t n = f.shape(0);
          const DoubleArray e = checked_matrix(E, n, p.observation_dim(), "E");
          const DoubleArray h = checked_matrix(H, p.action_dim(), n, "H");
          const DoubleArray z = checked_matrix(Z, n, p.observation_dim(), "Z");
          const auto eigen = [](const DoubleArray& a, py::ssize_t rows, py::ssize_t cols) {
            return Eigen::MatrixXd(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                                    Eigen::RowMajor>>(a.data(), rows, cols));
          };
          LinearController c(eigen(f, n, n), eigen(e, n, p.observation_dim()),
                             eigen(h, p.action_dim(), n), eigen(d, p.action_dim(), p.observation_dim()),
                             eigen(z, n, p.observation_dim()));
          return run_simulation(p, std::move(c), n_steps, seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("F"), py::arg("E"), py::arg("H"), py::arg("D"), py::arg("Z"), py::arg("n_steps"),
        py::arg("seed") = 0, py::arg("xi") = py::none(), py::arg("theta0") = py::none(),
        py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true,
        std::string(sim_doc).append(" A linear controller with a state of its own: a = H z + D y, z' = F z + E y "
                                    "from z = Z y on the first observation, on the model's observation y; F (n, n), "
                                    "E and Z (n, observation_dim), H (action_dim, n), D (action_dim, "
                                    "observation_dim), n >= 0.").c_str());
  m.def("simulate_classical",
        [](const Params& p, py::handle gains, int n_steps, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          const DoubleArray g = checked_matrix(gains, p.axes(), 3, "gains");
          AxisGains per_axis[kMaxAxes];
          for (int a = 0; a < p.axes(); ++a) per_axis[a] = {g.data()[3 * a], g.data()[3 * a + 1], g.data()[3 * a + 2]};
          return run_simulation(p, ClassicalController(p, per_axis), n_steps, seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("gains"), py::arg("n_steps"), py::arg("seed") = 0, py::arg("xi") = py::none(),
        py::arg("theta0") = py::none(), py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true,
        std::string(sim_doc).append(" The classical controller: tau_nc = -kp y_theta - kd y_omega - ki integral "
                                    "of y_theta dt, on the model's (delayed, noisy) observation y, on each axis with "
                                    "its gains: gains (Params.axes, 3) of (kp, kd, ki) per axis, AP first.").c_str());
}

}  // namespace pendulum_bindings
