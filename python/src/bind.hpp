// Shared pieces of the Python binding: the Context wrapper (GPU device or the CPU reference),
// numpy input/output helpers (zero-copy spans for float32 C-contiguous arrays) and the checks of
// input values that the library leaves to its callers (the CLI makes the same ones).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <sys/types.h>

#include "quatvk/context.hpp"
#include "quatvk/errors.hpp"
#include "quatvk/tracks.hpp"
#include "quatvk/types.hpp"

namespace quatvk {
struct AlignResult;
}  // namespace quatvk

namespace quatvk::py_bind {

namespace py = pybind11;

/// Validation-layer messages seen by any Context of this process (the tests fail on any).
extern std::atomic<std::uint64_t> gValidationMessages;

/// A Python-side Context: either a Vulkan device (quatvk::Context) or the double CPU reference
/// (quatvk::cpu, float data). Remembers the process that created it: a Vulkan context cannot be
/// used in a process forked from its creator.
class QvkContext {
public:
    /// spec: "" = the CLI's default choice ($QUATVK_DEVICE, else the best device), "cpu", an index
    /// or a name substring. Call without the GIL.
    explicit QvkContext(const std::string& spec);
    ~QvkContext();
    QvkContext(const QvkContext&) = delete;
    QvkContext& operator=(const QvkContext&) = delete;

    bool cpu() const { return cpu_; }
    /// The Vulkan context; throws VulkanError when used in a forked child.
    Context& gpu();
    const std::string& spec() const { return spec_; }
    pid_t pid() const { return pid_; }
    Context* raw() { return ctx_.get(); }

private:
    std::string spec_;
    bool cpu_ = false;
    pid_t pid_;
    std::unique_ptr<Context> ctx_;
};

/// Releases the GIL around a library call (use it instead of py::gil_scoped_release). At
/// interpreter exit the atexit handler of the module waits until no thread is inside such a scope;
/// from then on a thread other than the exiting one that enters or leaves one stops there for good
/// (sleeps, never takes the GIL again). Without it a daemon thread coming back from a call while the
/// interpreter finalises would be ended by Python inside pybind11's noexcept destructor of
/// gil_scoped_release: std::terminate, exit status 134.
class NoGil {
public:
    NoGil();
    ~NoGil();
    NoGil(const NoGil&) = delete;
    NoGil& operator=(const NoGil&) = delete;

private:
    PyThreadState* state_ = nullptr;
};

/// ctx argument of every function: None = the per-process default context.
std::shared_ptr<QvkContext> resolve(const py::object& ctx);

/// Every data pointer handed to the library by the last call on this thread (debug hook for the
/// zero-copy tests), how many inputs had to be converted (copied) by it, and when slerp / nlerp
/// checked the input values.
struct CallRecord {
    std::vector<std::uintptr_t> pointers;
    std::size_t converted = 0;
    /// slerp / nlerp: when the value checks ran: "before" the call, "after" it (the kernel flagged
    /// an input, did not report, or the call threw), "skipped" (the kernels saw every input usable).
    const char* valueChecks = "";
};
CallRecord& lastCall();

/// A numpy input as the library sees it: a float32 C-contiguous array (the caller's own buffer
/// where it already was one, else a converted copy that this object keeps alive).
struct In {
    py::array arr;
    const void* ptr = nullptr;
    std::size_t n = 0;    ///< elements (quaternions, vectors, matrices, scalars)
    bool single = false;  ///< an unbatched input: (4,), (3,), (3, 3) or a scalar
    bool finite = false;  ///< every value is known to be finite (seen while casting): checkFinite has nothing to scan
    std::string name;
    template <class T> std::span<const T> span() const { return {static_cast<const T*>(ptr), n}; }
    template <class T> const T& at(std::size_t i) const { return static_cast<const T*>(ptr)[i]; }
};

/// Item shapes of the inputs.
enum class Item { quat, vec3, mat3, axisAngle, scalar };

/// obj (any array-like) as a C-contiguous array of dtype (obj itself where it already is one). A
/// failed allocation raises MemoryError naming fn and name; anything else that numpy cannot
/// convert raises ValueError "fn: name is not a numeric array".
py::array convertArray(const py::handle& obj, const py::dtype& dtype, const std::string& fn, const std::string& name);

/// Converts obj (any array-like) to an In of the given item shape; raises ValueError naming `name`
/// on a wrong shape. Only a float32 C-contiguous aligned ndarray is used in place.
In input(const py::handle& obj, const std::string& fn, const std::string& name, Item item);
/// The same for float64 data (track times): used in place when already float64 C-contiguous.
In inputDouble(const py::handle& obj, const std::string& fn, const std::string& name);
/// Index arrays (CSR offsets): any integer array, converted to uint32, checked: n + 1 entries
/// from 0 to `total`, non-decreasing.
std::vector<std::uint32_t> offsetsInput(const py::handle& obj, const std::string& fn, const std::string& name,
                                        std::size_t total);

/// Value checks (no GIL needed); throw InvalidArgument naming function, argument and index.
void checkQuats(const In& in, const std::string& fn);
void checkFinite(const In& in, const std::string& fn);
/// An Euler sequence argument: EulerSeq::parse, its error prefixed "fn: seq: " (ValueError).
EulerSeq seqArg(const std::string& fn, const std::string& seq);
void checkMatrices(const In& in, const std::string& fn);
void checkWeights(const In& in, const std::string& fn);
/// The points of an alignment (align.cpp): src and dst (N, 3), weights None or (N,); the
/// messages name the function, the argument and the shapes.
struct AlignPoints {
    In src, dst, w;
    bool weighted = false;
};
AlignPoints alignPoints(const char* fn, const py::object& src, const py::object& dst, const py::object& weights);
/// Every point finite and, where given, every weight finite and >= 0 (ValueError naming the row).
void checkPoints(const AlignPoints& p, const char* fn);
/// align_groups' dict of per-group results (align.cpp): quat (G, 4), translation (G, 3), scale, rmsd,
/// flags (G,) and covariance (G, 6, 6).
py::dict alignGroupsDict(std::span<const AlignResult> res);

/// A fresh float32 array of n items of the given trailing shape (no leading axis if single).
py::array_t<float> output(bool single, std::size_t n, std::vector<py::ssize_t> item);
/// A fresh C-contiguous float32 array of this shape: from the output pool from 1 MB (blocks kept
/// after Python frees them, paged in already), else numpy's own allocation.
py::array_t<float> pooledFloats(const std::vector<py::ssize_t>& shape);
template <class T> T* outPtr(py::array& a) { return static_cast<T*>(a.mutable_data()); }
/// The per-item gimbal-lock flags beside a (N, 3) angle output: (N,) bool, or () for a single input.
py::array_t<bool> gimbalOutput(const In& a);
/// a's float32 values times k (in double, rounded once): radians to degrees and back.
void scaleInPlace(py::array& a, double k);

/// Broadcast size of inputs that each have N elements or one; throws ValueError otherwise.
std::size_t broadcast(const std::string& fn, std::initializer_list<const In*> ins);

/// Mode names of the tracks API ("slerp", "nlerp", "step", "cubicspline"; "error", "clamp",
/// "extend"); throw InvalidArgument naming the function, the argument and the valid names.
Interp parseInterp(const std::string& fn, const std::string& s);
Extrapolate parseExtrapolate(const std::string& fn, const std::string& s);

void bindOps(py::module_& m);
void bindMrp(py::module_& m);         ///< to_mrp, from_mrp (before bindOps: it binds the catalog rows without one)
void bindPose(py::module_& m);        ///< pose_apply .. pose_from_dual_quat (before bindOps, as bindMrp)
void bindPoseMotion(py::module_& m);  ///< pose_sclerp, pose_pow, pose_mean (pose_motion.cpp)
void bindAlign(py::module_& m);
void bindAlignRansac(py::module_& m);  ///< align_ransac, RansacResult (after bindAlign: derives AlignResult)
void bindAlignRobust(py::module_& m);  ///< _align_robust, _align_groups_robust (after bindAlign)
void bindTracks(py::module_& m);
void bindRigidTracks(py::module_& m);  ///< sample_rigid_tracks (rigid_tracks.cpp)
void bindSymmetry(py::module_& m);
void bindDavenport(py::module_& m);
void bindSkin(py::module_& m);

}  // namespace quatvk::py_bind
