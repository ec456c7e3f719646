// The body's axes: AP (antero-posterior, sagittal plane) and ML (medio-lateral, frontal
// plane). A per-axis quantity is declared once, in a list over its axes; its name on each
// axis comes from one spelling rule here, so that a model, its signals, its columns and its
// parameters carry N axes without a name written per axis.
#pragma once

#include <cstddef>

namespace pendulum {

inline constexpr int kMaxAxes = 2;
inline constexpr const char* kAxisNames[kMaxAxes] = {"ap", "ml"};
// The words that open a description on each axis ("" for AP, whose quantities keep their plain description).
inline constexpr const char* kAxisAdjectives[kMaxAxes] = {"", "medio-lateral "};

// A name or description spelled for one axis, held by value so that the lists built from it at
// compile time can hand out const char* that live as long as the program.
template <std::size_t N>
struct AxisText {
  char text[N] = {};

  constexpr AxisText() = default;
  // a + b + c, cut at N - 1 characters.
  constexpr AxisText(const char* a, const char* b, const char* c) {
    std::size_t n = 0;
    append(n, a), append(n, b), append(n, c);
  }
  constexpr const char* c_str() const { return text; }

 private:
  constexpr void append(std::size_t& n, const char* part) {
    for (; *part != '\0' && n + 1 < N; ++part) text[n++] = *part;
  }
};

// The spelling rule. A signal or column: the AP axis's name is the plain name, another axis's
// has its name appended ("cop", "cop_ml"). A parameter: another axis's has its name in front
// ("stiffness", "ml_stiffness"). A description: another axis's opens with its adjective.
template <std::size_t N = 48>
constexpr AxisText<N> suffixed_name(const char* base, int axis) {
  return axis == 0 ? AxisText<N>(base, "", "") : AxisText<N>(base, "_", kAxisNames[axis]);
}
template <std::size_t N = 48>
constexpr AxisText<N> prefixed_name(const char* base, int axis) {
  return axis == 0 ? AxisText<N>(base, "", "") : AxisText<N>(kAxisNames[axis], "_", base);
}
template <std::size_t N = 160>
constexpr AxisText<N> axis_description(const char* doc, int axis) {
  return AxisText<N>(kAxisAdjectives[axis], doc, "");
}

}  // namespace pendulum
