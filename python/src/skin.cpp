// Skinning (quatvk/skin.hpp): skin, linear-blend and dual-quaternion skinning of characters.
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "bind.hpp"
#include "common/skin_checks.hpp"
#include "quatvk/skin.hpp"

namespace quatvk::py_bind {
namespace {

const detail::SkinArgNames kNames{"vertices", "bone_indices", "bone_weights", "transforms"};

std::string shapeOf(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

/// obj as a C-contiguous aligned float32 array (float64 and other numbers cast as numpy does).
py::array floats(const py::handle& obj, const std::string& fn, const char* name) {
    py::array a = convertArray(obj, py::dtype::of<float>(), fn, name);
    if (!(a.flags() & py::detail::npy_api::NPY_ARRAY_ALIGNED_)) {
        py::array_t<float, py::array::c_style> copy(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
        std::memcpy(copy.mutable_data(), a.data(), std::size_t(a.nbytes()));
        a = copy;
    }
    if (a.ptr() != obj.ptr()) lastCall().converted++;
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(a.data()));
    return a;
}

/// Any integer array (V, K) as uint32; a negative entry, or one beyond uint32, is a ValueError
/// naming [row, column].
std::vector<std::uint32_t> indices(const py::handle& obj, const std::string& fn, std::size_t bones, py::array& arr) {
    arr = py::array::ensure(obj);
    if (!arr) throw InvalidArgument(fn + ": bone_indices is not a numeric array");
    const char kind = arr.dtype().kind();
    if (kind != 'i' && kind != 'u')
        throw InvalidArgument(fn + ": bone_indices must be integers, got dtype " + std::string(py::str(arr.dtype())));
    if (arr.ndim() != 2) throw InvalidArgument(fn + ": bone_indices must have shape (V, K), got " + shapeOf(arr));
    const std::size_t n = std::size_t(arr.size()), k = std::size_t(arr.shape(1));
    std::vector<std::uint32_t> out(n);
    auto bad = [&](std::size_t i, const std::string& v, const char* why) {
        return InvalidArgument(fn + ": bone_indices[" + std::to_string(k ? i / k : 0) + ", " +
                               std::to_string(k ? i % k : 0) + "] = " + v + " " + why +
                               " (B = " + std::to_string(bones) + ")");
    };
    if (kind == 'i') {
        py::array a = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(arr);
        const auto* v = static_cast<const std::int64_t*>(a.data());
        for (std::size_t i = 0; i < n; ++i) {
            if (v[i] < 0) throw bad(i, std::to_string(v[i]), "is negative: not a bone");
            if (std::uint64_t(v[i]) > std::numeric_limits<std::uint32_t>::max())
                throw bad(i, std::to_string(v[i]), "is not a bone");
            out[i] = std::uint32_t(v[i]);
        }
    } else {
        py::array a = py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast>::ensure(arr);
        const auto* v = static_cast<const std::uint64_t*>(a.data());
        for (std::size_t i = 0; i < n; ++i) {
            if (v[i] > std::numeric_limits<std::uint32_t>::max()) throw bad(i, std::to_string(v[i]), "is not a bone");
            out[i] = std::uint32_t(v[i]);
        }
    }
    return out;
}

}  // namespace

void bindSkin(py::module_& m) {
    m.def(
        "skin",
        [](const py::object& vertices, const py::object& boneIndices, const py::object& boneWeights,
           const py::object& transforms, const std::string& method, const py::object& ctx) {
            const std::string fn = "skin";
            lastCall() = {};
            SkinMethod sm;
            if (method == "lbs") sm = SkinMethod::linear;
            else if (method == "dqs") sm = SkinMethod::dualQuaternion;
            else throw InvalidArgument(fn + ": unknown method '" + method + "' (lbs or dqs)");
            auto c = resolve(ctx);
            py::array t = floats(transforms, fn, "transforms");
            if (!((t.ndim() == 2 || t.ndim() == 3) && t.shape(t.ndim() - 1) == 7))
                throw InvalidArgument(fn +
                                      ": transforms must have shape (B, 7) or (C, B, 7) [x, y, z, w, tx, ty, tz], "
                                      "got " +
                                      shapeOf(t));
            const bool single = t.ndim() == 2;
            const std::size_t nc = single ? 1 : std::size_t(t.shape(0)), nb = std::size_t(t.shape(t.ndim() - 2));
            if (nb == 0) throw InvalidArgument(fn + ": transforms has no bones: at least one is needed");
            py::array v = floats(vertices, fn, "vertices");
            if (!(v.ndim() == 2 && v.shape(1) == 3))
                throw InvalidArgument(fn + ": vertices must have shape (V, 3), got " + shapeOf(v));
            const std::size_t nv = std::size_t(v.shape(0));
            py::array iarr;
            const std::vector<std::uint32_t> idx = indices(boneIndices, fn, nb, iarr);
            py::array w = floats(boneWeights, fn, "bone_weights");
            if (!(w.ndim() == 2 && w.shape(0) == iarr.shape(0) && w.shape(1) == iarr.shape(1)))
                throw InvalidArgument(fn + ": bone_weights must have the shape of bone_indices " + shapeOf(iarr) +
                                      ", got " + shapeOf(w));
            if (std::size_t(iarr.shape(0)) != nv)
                throw InvalidArgument(fn + ": bone_indices must have one row per vertex (" + std::to_string(nv) +
                                      "), got shape " + shapeOf(iarr));
            const std::size_t k = std::size_t(iarr.shape(1));
            if (k == 0 || k > kSkinMaxInfluences)
                throw InvalidArgument(fn + ": K = " + std::to_string(k) + " influences per vertex, must be 1 to " +
                                      std::to_string(kSkinMaxInfluences));
            const SkinRig rig{
                {static_cast<const Vec3*>(v.data()), nv}, idx, {static_cast<const float*>(w.data()), nv * k}, k, nb};
            const std::span<const float> ts(static_cast<const float*>(t.data()), nc * nb * kSkinPoseSize);
            std::vector<py::ssize_t> shape;
            if (!single) shape.push_back(py::ssize_t(nc));
            shape.insert(shape.end(), {py::ssize_t(nv), 3});
            py::array out = pooledFloats(shape);
            {
                NoGil nogil;
                detail::checkSkinValues("skin", rig, ts, kNames);
                std::span<Vec3> o(outPtr<Vec3>(out), nc * nv);
                if (c->cpu()) cpu::skin<float>(sm, rig, ts, o);
                else gpu::skin(c->gpu(), sm, rig, ts, o);
            }
            return out;
        },
        py::arg("vertices"), py::arg("bone_indices"), py::arg("bone_weights"), py::arg("transforms"),
        py::arg("method") = "lbs", py::kw_only(), py::arg("ctx") = py::none(),
        R"doc(Skinning of characters: linear blend ("lbs") or dual quaternion ("dqs", Kavan et al. 2007).

vertices: (V, 3); bone_indices: (V, K) integers, 1 <= K <= 8; bone_weights: (V, K), each row
summing to 1 within 1e-5 (used as given); transforms: (B, 7) or (C, B, 7) bone transforms
x, y, z, w, tx, ty, tz (a quaternion of any non-zero norm, then a translation: p -> R p + t).
lbs: sum_k w_k (R_k v + t_k). dqs: each influence's unit dual quaternion sign-aligned with the
vertex's first influence (column 0), blended with the weights, normalised by its real part's norm.
Returns float32 (V, 3), or (C, V, 3) for (C, B, 7) transforms. Raises ValueError naming the row for
a weight row off 1, a negative or too large bone index, a zero or non-finite transform, a NaN or
infinite vertex or weight, shapes, an unknown method, a dual-quaternion blend with no rotation.)doc");
}

}  // namespace quatvk::py_bind
