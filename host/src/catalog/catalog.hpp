// The catalog of element-wise operations as C++ data (the rows: catalog/elementwise.def). Internal;
// also read by the bench and the Python module. Checked at build time against shaders/ops.h.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>

#include "quatvk/pose.hpp"
#include "quatvk/tolerances.hpp"
#include "quatvk/types.hpp"
#include "shaders/ops.h"

namespace quatvk::catalog {

/// One value per catalog row, in QVK_OP_* order (the value is the op id the shaders see).
enum class Op : std::uint8_t {
#define QVK_ELEMENTWISE(ID, api, ...) api,
#include "catalog/elementwise.def"
    count_
};
inline constexpr std::size_t kCount = std::size_t(Op::count_);

/// The call's shape (elementwise.def: form).
enum class Form : std::uint8_t { unary, unary_angles, multiply, rotate, to_euler, from_euler };
/// An item type of an input or output; none: no second input.
enum class Item : std::uint8_t { none, quat, vec3, mat3, axis_angle, pose, mat4, exp_coords, dual_quat };
/// The error measure (quatvk::compare): quat (either sign), quat_w (canonical sign), ...
enum class Metric : std::uint8_t {
    quat,
    quat_w,
    matrix,
    rotvec,
    axis_angle,
    euler,
    point,
    mrp,
    pose,
    matrix4,
    exp_coords,
    dual_quat
};

template <class T> constexpr Item itemOf();
template <> constexpr Item itemOf<void>() { return Item::none; }
template <> constexpr Item itemOf<Quat>() { return Item::quat; }
template <> constexpr Item itemOf<Vec3>() { return Item::vec3; }
template <> constexpr Item itemOf<Mat3>() { return Item::mat3; }
template <> constexpr Item itemOf<AxisAngle>() { return Item::axis_angle; }
template <> constexpr Item itemOf<Pose>() { return Item::pose; }
template <> constexpr Item itemOf<Mat4>() { return Item::mat4; }
template <> constexpr Item itemOf<ExpCoords>() { return Item::exp_coords; }
template <> constexpr Item itemOf<DualQuat>() { return Item::dual_quat; }

/// float32 values in one item (0 for none).
constexpr std::size_t floats(Item i) {
    switch (i) {
        case Item::none: return 0;
        case Item::quat:
        case Item::axis_angle: return 4;
        case Item::vec3: return 3;
        case Item::mat3: return 9;
        case Item::pose: return 7;
        case Item::mat4: return 16;
        case Item::exp_coords: return 6;
        case Item::dual_quat: return 8;
    }
    return 0;
}

struct Entry {
    Op op;
    std::int32_t id;    ///< QVK_OP_* (shaders/ops.h)
    const char* api;    ///< C++ name
    const char* snake;  ///< snake_case name (Python, bench, shader)
    Form form;
    Item in, in2, out;
    double tolerance;  ///< quatvk/tolerances.hpp
    Metric metric;
    std::uint64_t cpuCrossover;  ///< items from which a CPU device runs the call; max() = never
    bool bench;                  ///< timed by `quatvk bench`

    /// Bytes read and written per item (float32 data).
    constexpr double bytesPerItem() const { return double(4 * (floats(in) + floats(in2) + floats(out))); }
};

inline constexpr std::uint64_t kNever = std::numeric_limits<std::uint64_t>::max();

inline constexpr std::array<Entry, kCount> kElementwise = {{
#define QVK_ELEMENTWISE(ID, api, snake, form, In, In2, Out, tol, metric, cross, bench) \
    {Op::api,                                                                          \
     QVK_OP_##ID,                                                                      \
     #api,                                                                             \
     #snake,                                                                           \
     Form::form,                                                                       \
     itemOf<In>(),                                                                     \
     itemOf<In2>(),                                                                    \
     itemOf<Out>(),                                                                    \
     tol,                                                                              \
     Metric::metric,                                                                   \
     std::uint64_t(cross) != 0 ? std::uint64_t(cross) : kNever,                        \
     (bench) != 0},
#include "catalog/elementwise.def"
}};

constexpr const Entry& entry(Op op) { return kElementwise[std::size_t(op)]; }

/// The row of a snake_case name, or nullptr.
constexpr const Entry* find(std::string_view snake) {
    for (const Entry& e : kElementwise)
        if (snake == e.snake) return &e;
    return nullptr;
}

constexpr bool rowsAgreeWithOpsH() {
    for (std::size_t i = 0; i < kCount; ++i)
        if (kElementwise[i].id != std::int32_t(i) || kElementwise[i].op != Op(i)) return false;
    return true;
}
static_assert(kCount == QVK_OP_COUNT,
              "catalog/elementwise.def and shaders/ops.h (QVK_OP_COUNT) must list the same operations");
static_assert(rowsAgreeWithOpsH(), "catalog/elementwise.def rows must be in QVK_OP_* order (shaders/ops.h)");

}  // namespace quatvk::catalog
