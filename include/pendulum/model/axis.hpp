// The body's axes: AP (antero-posterior, sagittal plane) and ML (medio-lateral, frontal
// plane). A per-axis quantity is declared once, in a list over its axes; its name on each
// axis comes from one spelling rule here, so that a model, its signals, its columns and its
// parameters carry N axes without a name written per axis.
#pragma once

#include <array>
#include <cstddef>

namespace pendulum {

inline constexpr int kMaxAxes = 2;
inline constexpr const char* kAxisNames[kMaxAxes] = {"ap", "ml"};
// The words that open a description on each axis ("" for AP, whose quantities keep their plain
// description): a signal's or column's ("medio-lateral centre of pressure"), a parameter's
// ("medio-lateral axis: passive ankle damping b").
inline constexpr const char* kAxisAdjectives[kMaxAxes] = {"", "medio-lateral "};
inline constexpr const char* kAxisLabels[kMaxAxes] = {"", "medio-lateral axis: "};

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
template <std::size_t N = 160>
constexpr AxisText<N> field_description(const char* doc, int axis) {
  return AxisText<N>(kAxisLabels[axis], doc, "");
}

// One entry of a per-axis list as spelled on one axis.
struct SpelledText {
  AxisText<48> name;
  AxisText<160> doc;
};
enum class NameRule { suffix, prefix };   // suffixed_name, prefixed_name
enum class DocRule { adjective, label };  // axis_description, field_description

// Every entry of `list` (each with .name and .doc) spelled on every axis: [entry][axis].
template <class Entry, std::size_t N>
constexpr std::array<std::array<SpelledText, kMaxAxes>, N> spell_per_axis(const Entry (&list)[N], NameRule names,
                                                                          DocRule docs) {
  std::array<std::array<SpelledText, kMaxAxes>, N> t{};
  for (std::size_t i = 0; i < N; ++i) {
    for (int axis = 0; axis < kMaxAxes; ++axis) {
      t[i][axis] = {names == NameRule::suffix ? suffixed_name(list[i].name, axis) : prefixed_name(list[i].name, axis),
                    docs == DocRule::adjective ? axis_description(list[i].doc, axis)
                                               : field_description(list[i].doc, axis)};
    }
  }
  return t;
}

}  // namespace pendulum
