// quatvk.align_ransac: RANSAC rigid alignment (quatvk/ransac.hpp). One problem: a RansacResult
// (an AlignResult with the inlier flags); ragged groups: the dict of align_groups plus inliers.
#include <cmath>
#include <cstring>

#include "bind.hpp"
#include "quatvk/ransac.hpp"

namespace quatvk::py_bind {

namespace {

struct RansacAlignResult : AlignResult {
    std::vector<std::uint8_t> inliers;
};

py::array_t<bool> boolArray(const std::vector<std::uint8_t>& v) {
    py::array_t<bool> a(py::ssize_t(v.size()));
    bool* p = a.mutable_data();
    for (std::size_t i = 0; i < v.size(); ++i) p[i] = v[i] != 0;
    return a;
}

}  // namespace

void bindAlignRansac(py::module_& m) {
    py::class_<RansacAlignResult, AlignResult>(
        m, "RansacResult", "Result of quatvk.align_ransac for one problem: an AlignResult with the inlier flags.")
        .def_property_readonly(
            "inliers", [](const RansacAlignResult& r) { return boolArray(r.inliers); },
            "(N,) bool: the points of the final fit (|dst - (R src + t)| <= threshold)")
        .def("__repr__", [](const RansacAlignResult& r) {
            std::size_t n = 0;
            for (auto v : r.inliers) n += v;
            return "RansacResult(quat=[" + std::to_string(r.q.x) + ", " + std::to_string(r.q.y) + ", " +
                   std::to_string(r.q.z) + ", " + std::to_string(r.q.w) + "], rmsd=" + std::to_string(r.rmsd) +
                   ", inliers=" + std::to_string(n) + ", flags=" + std::to_string(r.flags) + ")";
        });

    m.def(
        "align_ransac",
        [](const py::object& src, const py::object& dst, const py::object& offsets, double threshold,
           long long hypotheses, std::uint64_t seed, const py::object& ctx) -> py::object {
            const char* fn = "align_ransac";
            lastCall() = {};
            if (!(std::isfinite(threshold) && threshold > 0))
                throw InvalidArgument(std::string(fn) + ": threshold = " + std::to_string(threshold) +
                                      " must be a finite residual norm > 0");
            if (hypotheses < 1 || hypotheses > (long long)kRansacMaxHypotheses)
                throw InvalidArgument(std::string(fn) + ": hypotheses = " + std::to_string(hypotheses) +
                                      " must be 1 .. " + std::to_string(kRansacMaxHypotheses));
            auto c = resolve(ctx);
            In a = input(src, fn, "src", Item::vec3), b = input(dst, fn, "dst", Item::vec3);
            if (a.single || b.single) throw InvalidArgument(std::string(fn) + ": src and dst must have shape (N, 3)");
            if (a.n != b.n)
                throw InvalidArgument(std::string(fn) + ": src has " + std::to_string(a.n) + " points and dst " +
                                      std::to_string(b.n));
            const bool grouped = !offsets.is_none();
            std::vector<std::uint32_t> off =
                grouped ? offsetsInput(offsets, fn, "offsets", a.n) : std::vector<std::uint32_t>{0, std::uint32_t(a.n)};
            const std::size_t G = off.size() - 1;
            RansacOptions o;
            o.threshold = threshold;
            o.hypotheses = std::uint32_t(hypotheses);
            o.seed = seed;
            std::vector<AlignResult> res(G);
            std::vector<std::uint8_t> inl(a.n, 0);
            {
                NoGil nogil;
                checkFinite(a, fn);
                checkFinite(b, fn);
                if (c->cpu()) cpu::alignRansac<float>(a.span<Vec3>(), b.span<Vec3>(), off, res, inl, o);
                else gpu::alignRansac(c->gpu(), a.span<Vec3>(), b.span<Vec3>(), off, res, inl, o);
            }
            if (!grouped) {
                if (res[0].flags & kAlignNoConsensus)
                    throw InvalidArgument(std::string(fn) + ": no consensus: " +
                                          (a.n < 3 ? "fewer than 3 points (" + std::to_string(a.n) + ")"
                                                   : "no hypothesis of " + std::to_string(hypotheses) +
                                                         " has 3 or more points within threshold " +
                                                         std::to_string(threshold)));
                RansacAlignResult r;
                static_cast<AlignResult&>(r) = res[0];
                r.inliers = std::move(inl);
                return py::cast(std::move(r));
            }
            py::dict d = alignGroupsDict(res);
            d["inliers"] = boolArray(inl);
            return d;
        },
        py::arg("src"), py::arg("dst"), py::arg("offsets") = py::none(), py::kw_only(), py::arg("threshold"),
        py::arg("hypotheses") = 256, py::arg("seed") = 0, py::arg("ctx") = py::none(),
        R"doc(RANSAC rigid alignment with gross outliers: dst ~ R src + t on the inliers.

Per problem, `hypotheses` samples of 3 distinct points (drawn by a hash of seed, problem, hypothesis:
the same on every device) are fitted exactly and scored by the number of points with
|dst - (R src + t)| <= threshold (ties: the lower MSAC cost, then the lower index); the best is refined
by Horn fits of its inliers, re-selected until the set stops changing.

src, dst: (N, 3) finite; offsets: None (one problem) or (G + 1,) CSR as align_groups; threshold:
a residual norm in data units, finite, > 0. One problem: returns a RansacResult (an AlignResult
whose rmsd and covariance are over the inliers, weight = inlier count, plus inliers (N,) bool);
raises ValueError where there is no consensus (fewer than 3 points, no hypothesis with 3 inliers).
Groups: returns the dict of align_groups plus inliers (N,) bool; a group without consensus gets
flags 64 (identity, zero translation, NaN covariance, no inliers).)doc");
}

}  // namespace quatvk::py_bind
