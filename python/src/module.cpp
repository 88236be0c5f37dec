// The extension module quatvk._quatvk: contexts, devices, errors, input handling, validate().
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include <pthread.h>
#include <sys/mman.h>
#include <unistd.h>

#include "bind.hpp"
#include "common/parallel.hpp"
#include "quatvk/validate.hpp"
#include "quatvk/version.hpp"

namespace quatvk::py_bind {

std::atomic<std::uint64_t> gValidationMessages{0};

// ---- the GIL around library calls, and interpreter exit -----------------------------------------------

namespace {

// Threads inside a NoGil scope, counted from the GIL's release until it is taken back (so the
// exit handler cannot see 0 while a thread still waits for the GIL in ~NoGil).
std::atomic<std::size_t> gCallsInFlight{0};
std::atomic<bool> gExiting{false};
thread_local bool tExitThread = false;  // the thread running the exit handler

[[noreturn]] void stopHere() {
    for (;;) std::this_thread::sleep_for(std::chrono::hours(24));
}

/// atexit handler (runs before the interpreter finalises, GIL held): waits until no other thread
/// is inside a library call; threads that come back from one, or start one, from now on stop
/// there (see NoGil). Daemon threads are ended by the process's exit as usual.
void waitForCallsAtExit() {
    tExitThread = true;
    gExiting = true;
    PyThreadState* s = PyEval_SaveThread();
    while (gCallsInFlight.load() != 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    PyEval_RestoreThread(s);
}

}  // namespace

NoGil::NoGil() {
    if (gExiting.load() && !tExitThread) {
        PyEval_SaveThread();
        stopHere();
    }
    gCallsInFlight++;
    state_ = PyEval_SaveThread();
}

NoGil::~NoGil() {
    if (gExiting.load() && !tExitThread) {
        gCallsInFlight--;
        stopHere();
    }
    PyEval_RestoreThread(state_);
    gCallsInFlight--;
}

// ---- contexts ---------------------------------------------------------------------------------------

QvkContext::QvkContext(const std::string& spec) : spec_(spec), pid_(::getpid()) {
    // "cpu", or no spec with QUATVK_DEVICE=cpu (as the CLI reads it): the CPU reference.
    const char* env = std::getenv("QUATVK_DEVICE");
    if (spec == "cpu" || (spec.empty() && env && std::string(env) == "cpu")) {
        cpu_ = true;
        return;
    }
    ContextOptions o;
    o.device = spec;  // "" = $QUATVK_DEVICE, else the best device (the CLI's choice)
    // Validation follows QUATVK_VALIDATION=1 inside the library; every message is counted here.
    o.onMessage = [](const char* severity, const char* message) {
        gValidationMessages++;
        std::fprintf(stderr, "quatvk: validation %s: %s\n", severity, message);
    };
    ctx_ = std::make_unique<Context>(std::move(o));
}

QvkContext::~QvkContext() {
    // A Vulkan context inherited through fork belongs to the parent's driver state: never destroy
    // it in the child (leak it instead).
    if (ctx_ && ::getpid() != pid_) (void)ctx_.release();
}

Context& QvkContext::gpu() {
    if (::getpid() != pid_)
        throw VulkanError("quatvk: this Context was created in process " + std::to_string(pid_) +
                              " and cannot be used in the forked process " + std::to_string(::getpid()) +
                              "; create a new quatvk.Context after the fork",
                          0);
    return *ctx_;
}

namespace {

std::mutex gDefaultMutex;
// Never destroyed by a static destructor (the Vulkan driver may be gone by then): an atexit
// handler registered at import destroys it while the interpreter still runs.
std::shared_ptr<QvkContext>& gDefault = *new std::shared_ptr<QvkContext>();

}  // namespace

std::shared_ptr<QvkContext> defaultContext() {
    std::shared_ptr<QvkContext> result;
    {
        NoGil nogil;
        std::lock_guard lock(gDefaultMutex);
        if (gDefault && gDefault->pid() != ::getpid()) {
            // Inherited through fork: leaked on purpose (see ~QvkContext), a fresh one made here.
            new std::shared_ptr<QvkContext>(std::move(gDefault));
            gDefault.reset();
        }
        if (!gDefault) gDefault = std::make_shared<QvkContext>("");
        result = gDefault;
    }
    return result;
}

std::shared_ptr<QvkContext> resolve(const py::object& ctx) {
    if (ctx.is_none()) return defaultContext();
    if (!py::isinstance<QvkContext>(ctx)) throw py::type_error("ctx must be a quatvk.Context or None");
    return ctx.cast<std::shared_ptr<QvkContext>>();
}

CallRecord& lastCall() {
    thread_local CallRecord r;
    return r;
}

// ---- inputs -------------------------------------------------------------------------------------------

namespace {

std::string shapeString(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    if (a.ndim() == 1) s += ",";
    return s + ")";
}

}  // namespace

py::array convertArray(const py::handle& obj, const py::dtype& dtype, const std::string& fn, const std::string& name) {
    // numpy's cast of a complex array to float drops the imaginary parts with only a warning: a
    // wrong answer with success. (Lists of complex numbers fail the cast below.)
    if (py::isinstance<py::array>(obj) && py::reinterpret_borrow<py::array>(obj).dtype().kind() == 'c')
        throw InvalidArgument(fn + ": " + name + " is complex (dtype " +
                              std::string(py::str(py::reinterpret_borrow<py::array>(obj).dtype())) +
                              "); pass real numbers (numpy.real(a) if the imaginary parts are zero)");
    auto& api = py::detail::npy_api::get();
    PyObject* r = api.PyArray_FromAny_(
        obj.ptr(), py::dtype(dtype).release().ptr(), 0, 0,
        py::detail::npy_api::NPY_ARRAY_ENSUREARRAY_ | py::array::c_style | py::array::forcecast, nullptr);
    if (r) return py::reinterpret_steal<py::array>(r);
    if (PyErr_ExceptionMatches(PyExc_MemoryError)) {
        // numpy could not allocate the converted copy: a MemoryError naming the argument (and numpy's
        // "Unable to allocate ..."), not a complaint about the values.
        py::error_already_set e;
        const std::string what = py::str(e.value());
        PyErr_SetString(PyExc_MemoryError, (fn + ": " + name + ": out of memory converting to a C-contiguous " +
                                            std::string(py::str(py::handle(dtype))) + " array (" + what + ")")
                                               .c_str());
        throw py::error_already_set();
    }
    PyErr_Clear();
    throw InvalidArgument(fn + ": " + name + " is not a numeric array");
}

namespace {

template <class T> py::array asArray(const py::handle& obj, const std::string& fn, const std::string& name) {
    using Exact = py::array_t<T, py::array::c_style>;
    constexpr int kAligned = py::detail::npy_api::NPY_ARRAY_ALIGNED_;
    if (py::isinstance<Exact>(obj)) {
        auto a = py::reinterpret_borrow<py::array>(obj);
        if (a.flags() & kAligned) return a;
    }
    // Converted once: float64 or other dtypes, non-contiguous or misaligned arrays, lists.
    py::array a = convertArray(obj, py::dtype::of<T>(), fn, name);
    if (a.ptr() == obj.ptr() && !(a.flags() & kAligned)) {
        py::array_t<T, py::array::c_style> copy(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
        std::memcpy(copy.mutable_data(), a.data(), std::size_t(a.nbytes()));
        a = copy;
    }
    lastCall().converted++;
    return a;
}

}  // namespace

In input(const py::handle& obj, const std::string& fn, const std::string& name, Item item) {
    In in;
    in.name = name;
    in.arr = asArray<float>(obj, fn, name);
    const py::array& a = in.arr;
    const auto nd = a.ndim();
    auto bad = [&](const char* want) {
        return InvalidArgument(fn + ": " + name + " must have shape " + want + ", got " + shapeString(a));
    };
    switch (item) {
        case Item::quat:
        case Item::axisAngle:
            if (!((nd == 1 || nd == 2) && a.shape(nd - 1) == 4))
                throw bad(item == Item::quat ? "(4,) or (N, 4)" : "(4,) or (N, 4) [x, y, z, angle]");
            in.single = nd == 1;
            in.n = nd == 1 ? 1 : std::size_t(a.shape(0));
            break;
        case Item::vec3:
            if (!((nd == 1 || nd == 2) && a.shape(nd - 1) == 3)) throw bad("(3,) or (N, 3)");
            in.single = nd == 1;
            in.n = nd == 1 ? 1 : std::size_t(a.shape(0));
            break;
        case Item::mat3:
            if (!((nd == 2 || nd == 3) && a.shape(nd - 1) == 3 && a.shape(nd - 2) == 3))
                throw bad("(3, 3) or (N, 3, 3)");
            in.single = nd == 2;
            in.n = nd == 2 ? 1 : std::size_t(a.shape(0));
            break;
        case Item::scalar:
            if (nd > 1) throw bad("() or (N,)");
            in.single = nd == 0;
            in.n = nd == 0 ? 1 : std::size_t(a.shape(0));
            break;
    }
    in.ptr = a.data();
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(in.ptr));
    return in;
}

In inputDouble(const py::handle& obj, const std::string& fn, const std::string& name) {
    In in;
    in.name = name;
    in.arr = asArray<double>(obj, fn, name);
    if (in.arr.ndim() != 1)
        throw InvalidArgument(fn + ": " + name + " must have shape (N,), got " + shapeString(in.arr));
    in.n = std::size_t(in.arr.shape(0));
    in.ptr = in.arr.data();
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(in.ptr));
    return in;
}

std::vector<std::uint32_t> offsetsInput(const py::handle& obj, const std::string& fn, const std::string& name,
                                        std::size_t total) {
    py::array any = py::array::ensure(obj);
    if (!any || any.ndim() != 1 || any.shape(0) < 1)
        throw InvalidArgument(fn + ": " + name +
                              " must be a 1-D integer array of groups + 1 offsets (CSR), starting at 0");
    const char kind = any.dtype().kind();
    if (kind != 'i' && kind != 'u')
        throw InvalidArgument(fn + ": " + name + " must be integers, got dtype " + std::string(py::str(any.dtype())));
    py::array a = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(any);
    const auto* v = static_cast<const std::int64_t*>(a.data());
    const std::size_t n = std::size_t(a.shape(0));
    std::vector<std::uint32_t> out(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (v[i] < 0 || v[i] > std::int64_t(total) || (i && v[i] < v[i - 1]) || (i == 0 && v[i] != 0))
            throw InvalidArgument(fn + ": " + name + "[" + std::to_string(i) + "] = " + std::to_string(v[i]) +
                                  ": offsets must start at 0, never decrease and end at " + std::to_string(total));
        out[i] = std::uint32_t(v[i]);
    }
    if (out.back() != total)
        throw InvalidArgument(fn + ": " + name + " ends at " + std::to_string(out.back()) + ", expected " +
                              std::to_string(total) + " (the number of items)");
    return out;
}

// ---- value checks -----------------------------------------------------------------------------------------

namespace {

std::string fmt(const float* v, int k) {
    if (k == 1) {
        char b[32];
        std::snprintf(b, sizeof b, "%.9g", double(v[0]));
        return b;
    }
    std::string s = "(";
    char b[32];
    for (int i = 0; i < k; ++i) {
        std::snprintf(b, sizeof b, "%.9g", double(v[i]));
        s += (i ? ", " : "") + std::string(b);
    }
    return s + ")";
}

std::string where(const In& in, std::size_t i) { return in.single ? in.name : in.name + "[" + std::to_string(i) + "]"; }

int widthOf(const In& in) {
    const auto nd = in.arr.ndim();
    if (nd == 0) return 1;
    std::size_t w = 1;
    for (py::ssize_t d = in.single ? 0 : 1; d < nd; ++d) w *= std::size_t(in.arr.shape(d));
    return int(w);
}

}  // namespace

namespace {

// The value checks scan the whole input before every call, so they must run at memory speed: a
// first pass over blocks of items folds a "bad" bit with integer operations the compiler
// vectorises (no early exit, no double conversion); only a block with a bad item is scanned again
// item by item to name the first one. The bit tests are exact: a float is NaN or infinite iff
// its exponent bits are all ones; a quaternion's double norm is zero iff all four floats are
// +-0, and non-finite iff one of them is (the squares of finite floats cannot overflow a double).
constexpr std::size_t kCheckBlock = 1024;

inline std::uint32_t bitsAt(const float* d, std::size_t i) {
    std::uint32_t u;
    std::memcpy(&u, d + i, 4);
    return u;
}

/// Whether any of the floats d[0 .. count) is NaN or infinite.
bool anyNonFinite(const float* d, std::size_t count) {
    std::uint32_t bad = 0;
    for (std::size_t i = 0; i < count; ++i) bad |= std::uint32_t((bitsAt(d, i) & 0x7f800000u) == 0x7f800000u);
    return bad != 0;
}

/// Whether any quaternion of q[0 .. count) has a non-finite component or is all zero.
bool anyBadQuat(const float* d, std::size_t count) {
    std::uint32_t bad = 0;
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t a = bitsAt(d, 4 * i), b = bitsAt(d, 4 * i + 1), c = bitsAt(d, 4 * i + 2),
                            e = bitsAt(d, 4 * i + 3);
        const std::uint32_t inf =
            std::uint32_t((a & 0x7f800000u) == 0x7f800000u) | std::uint32_t((b & 0x7f800000u) == 0x7f800000u) |
            std::uint32_t((c & 0x7f800000u) == 0x7f800000u) | std::uint32_t((e & 0x7f800000u) == 0x7f800000u);
        const std::uint32_t zero = std::uint32_t(((a | b | c | e) & 0x7fffffffu) == 0u);
        bad |= inf | zero;
    }
    return bad != 0;
}

}  // namespace

/// The index of the first block of kCheckBlock items (of n) for which bad(first, count) holds, or
/// n if none. From 2^19 items the blocks are scanned on the cores (detail::parallelFor: contiguous
/// slices; each stops at its first bad block, the smallest found wins).
template <class Bad> std::size_t firstBadBlock(std::size_t n, const Bad& bad) {
    const std::size_t blocks = (n + kCheckBlock - 1) / kCheckBlock;
    std::atomic<std::size_t> first{blocks};
    detail::parallelFor(blocks, (std::size_t(1) << 19) / kCheckBlock, [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1 && b < first.load(std::memory_order_relaxed); ++b)
            if (bad(b * kCheckBlock, std::min(kCheckBlock, n - b * kCheckBlock))) {
                std::size_t cur = first.load();
                while (b < cur && !first.compare_exchange_weak(cur, b)) {}
                return;
            }
    });
    return std::min(n, first.load() * kCheckBlock);
}

void checkQuats(const In& in, const std::string& fn) {
    const float* d = static_cast<const float*>(in.ptr);
    const std::size_t first =
        firstBadBlock(in.n, [d](std::size_t f, std::size_t c) { return anyBadQuat(d + 4 * f, c); });
    for (std::size_t i = first; i < std::min(in.n, first + kCheckBlock); ++i) {
        const float* q = d + 4 * i;
        const double n2 = double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3];
        if (!std::isfinite(n2) || n2 == 0.0)
            throw InvalidArgument(fn + ": " + where(in, i) + " = " + fmt(q, 4) +
                                  ": quaternion (x, y, z, w) has zero or non-finite norm; it is not a rotation");
    }
}

EulerSeq seqArg(const std::string& fn, const std::string& seq) {
    try {
        return EulerSeq::parse(seq);
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(fn + ": seq: " + e.what());
    }
}

void checkFinite(const In& in, const std::string& fn) {
    const float* d = static_cast<const float*>(in.ptr);
    const std::size_t w = std::size_t(widthOf(in));
    const std::size_t first =
        firstBadBlock(in.n, [d, w](std::size_t f, std::size_t c) { return anyNonFinite(d + w * f, w * c); });
    for (std::size_t i = first; i < std::min(in.n, first + kCheckBlock); ++i)
        for (std::size_t k = 0; k < w; ++k)
            if (!std::isfinite(d[w * i + k]))
                throw InvalidArgument(fn + ": " + where(in, i) + " = " + fmt(d + w * i, int(w)) + ": NaN or infinity");
}

void checkMatrices(const In& in, const std::string& fn) {
    checkFinite(in, fn);
    const float* d = static_cast<const float*>(in.ptr);
    for (std::size_t i = 0; i < in.n; ++i) {
        double m[9];
        for (int k = 0; k < 9; ++k) m[k] = d[9 * i + std::size_t(k)];
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                           m[2] * (m[3] * m[7] - m[4] * m[6]);
        double worst = 0;  // max |R^T R - I| entry, as the CLI checks
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                double s = 0;
                for (int k = 0; k < 3; ++k) s += m[3 * k + r] * m[3 * k + c];
                worst = std::max(worst, std::fabs(s - (r == c ? 1.0 : 0.0)));
            }
        char b[64];
        if (det <= 0) {
            std::snprintf(b, sizeof b, "%.6g", det);
            throw InvalidArgument(fn + ": " + where(in, i) + " has determinant " + b +
                                  "; a rotation has +1 (a reflection is not a rotation)");
        }
        if (worst > 0.05) {
            std::snprintf(b, sizeof b, "%.6g", worst);
            throw InvalidArgument(fn + ": " + where(in, i) + " is not a rotation (|R^T R - I| = " + b +
                                  " > 0.05); matrices are (3, 3), row-major, column vectors");
        }
    }
}

void checkWeights(const In& in, const std::string& fn) {
    const float* d = static_cast<const float*>(in.ptr);
    for (std::size_t i = 0; i < in.n; ++i)
        if (!std::isfinite(d[i]) || d[i] < 0) {
            char b[32];
            std::snprintf(b, sizeof b, "%.9g", double(d[i]));
            throw InvalidArgument(fn + ": " + where(in, i) + " = " + b + ": weights must be finite and >= 0");
        }
}

namespace {

// Output memory for large results. numpy takes a fresh mapping from the C library for every large
// array, and on first touch every 4 KiB page of it faults; for a 64 MB result that costs more than
// the GPU work itself (measured: a 4M-pair slerp spent about half its time there). Large outputs
// therefore come from this pool: blocks aligned to 2 MiB with transparent huge pages advised, and
// blocks of arrays that Python has freed kept (at most kPoolKeep bytes) for the next output of a
// similar size, already paged in. The arrays are ordinary writeable numpy arrays whose base
// object returns the block here when the last reference goes.
constexpr std::size_t kPoolMin = std::size_t(1) << 20;  // below: numpy's own allocation
constexpr std::size_t kHuge = std::size_t(2) << 20;
constexpr std::size_t kPoolKeep = std::size_t(512) << 20;  // freed bytes kept for reuse

struct Block {
    void* p = nullptr;
    std::size_t bytes = 0;
};

class OutputPool {
public:
    Block take(std::size_t want) {
        const std::size_t bytes = (want + kHuge - 1) / kHuge * kHuge;
        {
            std::lock_guard lock(m_);
            // The smallest kept block that fits and wastes at most half of itself.
            std::size_t best = free_.size();
            for (std::size_t i = 0; i < free_.size(); ++i)
                if (free_[i].bytes >= bytes && free_[i].bytes / 2 <= bytes &&
                    (best == free_.size() || free_[i].bytes < free_[best].bytes))
                    best = i;
            if (best != free_.size()) {
                Block b = free_[best];
                free_.erase(free_.begin() + std::ptrdiff_t(best));
                kept_ -= b.bytes;
                return b;
            }
        }
        // Map 2 MiB more, keep the 2 MiB-aligned part (huge pages need the alignment).
        void* raw = ::mmap(nullptr, bytes + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (raw == MAP_FAILED) throw std::bad_alloc();
        const auto at = reinterpret_cast<std::uintptr_t>(raw);
        const auto aligned = (at + kHuge - 1) / kHuge * kHuge;
        if (aligned > at) ::munmap(raw, aligned - at);
        const std::size_t tail = (at + bytes + kHuge) - (aligned + bytes);
        if (tail) ::munmap(reinterpret_cast<void*>(aligned + bytes), tail);
#ifdef MADV_HUGEPAGE
        ::madvise(reinterpret_cast<void*>(aligned), bytes, MADV_HUGEPAGE);
#endif
        return {reinterpret_cast<void*>(aligned), bytes};
    }
    void give(Block b) {
        std::lock_guard lock(m_);
        free_.push_back(b);
        kept_ += b.bytes;
        while (kept_ > kPoolKeep) {  // drop the oldest kept blocks
            ::munmap(free_.front().p, free_.front().bytes);
            kept_ -= free_.front().bytes;
            free_.erase(free_.begin());
        }
    }

private:
    std::mutex m_;
    std::vector<Block> free_;
    std::size_t kept_ = 0;
};

OutputPool& outputPool() {
    static auto* pool = new OutputPool();  // never destroyed: arrays may outlive module teardown
    return *pool;
}

}  // namespace

py::array_t<float> output(bool single, std::size_t n, std::vector<py::ssize_t> item) {
    std::vector<py::ssize_t> shape;
    if (!single) shape.push_back(py::ssize_t(n));
    shape.insert(shape.end(), item.begin(), item.end());
    std::size_t count = 1;
    for (py::ssize_t d : shape) count *= std::size_t(d);
    if (count * sizeof(float) < kPoolMin) return py::array_t<float>(shape);
    auto* block = new Block(outputPool().take(count * sizeof(float)));
    py::capsule base(block, [](void* p) {
        auto* b = static_cast<Block*>(p);
        outputPool().give(*b);
        delete b;
    });
    return py::array_t<float>(shape, static_cast<float*>(block->p), base);
}

std::size_t broadcast(const std::string& fn, std::initializer_list<const In*> ins) {
    std::size_t n = 1;
    bool ok = true;
    for (const In* in : ins)
        if (!in->single && in->n != 1) {
            if (n == 1) n = in->n;
            else if (in->n != n) ok = false;
        }
    if (!ok) {
        std::string msg = fn + ": cannot broadcast";
        for (const In* e : ins)
            msg += " " + e->name + " (" + (e->single ? std::string("one") : std::to_string(e->n)) + ")";
        throw InvalidArgument(msg + "; each must have N elements or one");
    }
    return n;
}

// ---- devices ------------------------------------------------------------------------------------------

namespace {

py::dict deviceDict(const DeviceInfo& d) {
    py::dict r;
    r["index"] = d.index;
    r["name"] = d.name;
    r["type"] = d.type;
    r["api"] = d.driver;
    r["apiVersion"] = std::to_string(d.apiVersion >> 22) + "." + std::to_string((d.apiVersion >> 12) & 0x3ff) + "." +
                      std::to_string(d.apiVersion & 0xfff);
    r["suitable"] = d.suitable;
    r["rejected"] = d.rejected;
    r["maxStorageBufferRange"] = d.maxStorageBufferRange;
    r["maxComputeWorkGroupCount"] = d.maxComputeWorkGroupCount;
    r["maxComputeWorkGroupInvocations"] = d.maxComputeWorkGroupInvocations;
    r["subgroupSize"] = d.subgroupSize;
    r["deviceLocalBytes"] = d.deviceLocalBytes;
    r["unifiedMemory"] = d.hostVisibleDeviceMemory;
    r["computeQueueFamily"] = d.computeQueueFamily;
    r["transferQueueFamily"] = d.transferQueueFamily;  // -1: none (as `quatvk devices --json`)
    return r;
}

}  // namespace

}  // namespace quatvk::py_bind

namespace py = pybind11;
using namespace quatvk;
using namespace quatvk::py_bind;

PYBIND11_MODULE(_quatvk, m) {
    m.doc() = "quatvk: batched quaternion math on Vulkan compute shaders (the compiled core of the quatvk package)";
    m.attr("__version__") = quatvk::kVersion;  // from CMake's project(VERSION), through quatvk/version.hpp

    static py::exception<VulkanError> vkError(m, "VulkanError", PyExc_RuntimeError);
    static py::exception<NoLoaderError> noLoader(m, "NoLoaderError", vkError.ptr());
    static py::exception<NoDeviceError> noDevice(m, "NoDeviceError", vkError.ptr());
    static py::exception<DeviceLostError> deviceLost(m, "DeviceLostError", vkError.ptr());
    static py::exception<OutOfMemoryError> outOfMemory(m, "OutOfMemoryError", vkError.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const NoLoaderError& e) {
            PyErr_SetString(noLoader.ptr(), e.what());
        } catch (const NoDeviceError& e) {
            PyErr_SetString(noDevice.ptr(), e.what());
        } catch (const DeviceLostError& e) {
            PyErr_SetString(deviceLost.ptr(), e.what());
        } catch (const OutOfMemoryError& e) {
            PyErr_SetString(outOfMemory.ptr(), e.what());
        } catch (const VulkanError& e) {
            PyErr_SetString(vkError.ptr(), e.what());
        } catch (const InvalidArgument& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const InputError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const std::bad_alloc&) {
            PyErr_SetString(PyExc_MemoryError, "quatvk: out of host memory");
        }
        // anything else: pybind11's own translators (RuntimeError, ...)
    });

    py::class_<QvkContext, std::shared_ptr<QvkContext>>(m, "Context", R"doc(
A quatvk device: one Vulkan instance, device and queue, or the double-precision CPU reference.

Context(device=None)
    device=None: the same choice as the quatvk CLI: $QUATVK_DEVICE if set ("cpu" included), else the best
    device (discrete > integrated > virtual > CPU such as lavapipe).
    A str: "cpu" for the CPU reference (quatvk::cpu: float32 data, double arithmetic, no
    Vulkan); "auto" for the best device with the automatic policy (element-wise calls smaller
    than the crossover of their operation on that device run on the host's cores, with the same
    tolerances; ctx.last_path tells which ran); else a case-insensitive substring of the device
    name, or a decimal index.
    An int: the index in quatvk.devices().
With QUATVK_VALIDATION=1 the Khronos validation layer is on and every message is printed to
stderr and counted (quatvk._quatvk._validation_messages()).

A Context may be shared by Python threads (calls release the GIL and run concurrently). It
cannot be used in a process forked from the one that created it (VulkanError): create one after
the fork. Raises NoDeviceError / NoLoaderError (subclasses of VulkanError).)doc")
        .def(py::init([](const py::object& device) {
                 std::string spec;
                 if (device.is_none()) spec = "";
                 else if (py::isinstance<py::bool_>(device))
                     throw py::type_error("device must be None, a str or an int");
                 else if (py::isinstance<py::int_>(device) ||
                          (!py::isinstance<py::str>(device) && PyIndex_Check(device.ptr()))) {
                     // an int or any integer type (numpy's): its exact value, however large
                     const py::int_ index = py::reinterpret_steal<py::int_>(PyNumber_Index(device.ptr()));
                     if (!index) throw py::error_already_set();
                     int overflow = 0;
                     const long long i = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
                     const std::string shown = py::str(py::handle(index));
                     if (overflow < 0 || (!overflow && i < 0))
                         throw py::value_error("Context: device index must be >= 0, got " + shown);
                     if (overflow > 0 || i > 0xffffffffLL)
                         throw py::value_error("Context: device index " + shown +
                                               " is out of range (quatvk.devices() lists the devices, indices from 0)");
                     spec = std::to_string(i);
                 } else if (py::isinstance<py::str>(device)) {
                     spec = device.cast<std::string>();
                     if (spec.empty())
                         throw py::value_error("device name must not be empty (use None for the default)");
                 } else throw py::type_error("device must be None, a str or an int");
                 NoGil nogil;
                 return std::make_shared<QvkContext>(spec);
             }),
             py::arg("device") = py::none())
        .def_property_readonly(
            "device",
            [](QvkContext& c) -> py::dict {
                if (c.cpu()) {
                    py::dict r;
                    r["index"] = py::none();
                    r["name"] = "cpu";
                    r["type"] = "reference";
                    r["api"] = "quatvk::cpu (double arithmetic)";
                    r["suitable"] = true;
                    r["rejected"] = "";
                    r["unifiedMemory"] = true;
                    return r;
                }
                return deviceDict(c.gpu().device());
            },
            "The device as a dict, with the keys of `quatvk devices --json` (index, name, type, ...).")
        .def_property_readonly("is_cpu", &QvkContext::cpu, "True for Context(\"cpu\"), the CPU reference.")
        .def_property_readonly(
            "direct_mapping", [](QvkContext& c) { return c.cpu() || c.gpu().directMapping(); },
            "Whether buffers live in host-visible memory (unified memory: no staging copies).")
        .def_property_readonly(
            "last_submits", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().lastSubmits(); },
            "Queue submissions of the last operation on this context (any thread).")
        .def_property_readonly(
            "last_dispatches", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().lastDispatches(); },
            "Compute dispatches of the last operation on this context (any thread).")
        .def_property_readonly(
            "policy",
            [](QvkContext& c) -> std::string {
                if (c.cpu()) return "cpu";
                return c.gpu().policy() == DevicePolicy::automatic ? "auto" : "device";
            },
            "'device' (every call on the Vulkan device), 'auto' (Context('auto'): element-wise calls below the\n"
            "crossover size run on the host's cores) or 'cpu'.")
        .def_property_readonly(
            "last_path",
            [](QvkContext& c) -> std::string {
                if (c.cpu()) return "cpu";
                switch (c.gpu().lastPath()) {
                    case CallPath::device: return "device";
                    case CallPath::host: return "host";
                    case CallPath::none: break;
                }
                return "none";
            },
            "Where this thread's last operation on this context ran: 'device', 'host' (the auto policy kept it on\n"
            "the CPU cores), 'none' (no operation yet), or 'cpu' for Context('cpu').")
        .def_property_readonly(
            "last_input_flag",
            [](QvkContext& c) -> std::string {
                if (c.cpu()) return "not_reported";
                switch (c.gpu().lastInputFlag()) {
                    case InputFlag::clean: return "clean";
                    case InputFlag::flagged: return "flagged";
                    case InputFlag::notReported: break;
                }
                return "not_reported";
            },
            "What the kernels of this thread's last operation on this context saw of its inputs (C++\n"
            "Context::lastInputFlag): 'clean' or 'flagged' (a NaN, infinite or all-zero quaternion, a NaN or\n"
            "infinite t) after slerp / nlerp on a device; 'not_reported' for every other operation, an empty call\n"
            "and Context('cpu'). slerp / nlerp use it to skip their value scan when 'clean'.")
        .def_property_readonly("validation_errors",
                               [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().validationErrors(); })
        .def_property_readonly(
            "validation_warnings",
            [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().validationWarnings(); })
        .def("__repr__", [](QvkContext& c) {
            return c.cpu() ? std::string("quatvk.Context('cpu')") : "quatvk.Context(" + c.gpu().device().name + ")";
        });

    m.def(
        "devices",
        [] {
            std::vector<DeviceInfo> devs;
            std::string chosen;
            {
                NoGil nogil;
                devs = Context::enumerate();
                try {
                    QvkContext probe("");
                    chosen = probe.gpu().device().name;
                } catch (const NoDeviceError&) {}
            }
            py::list out;
            for (const auto& d : devs) {
                py::dict r = deviceDict(d);
                r["chosen"] = d.name == chosen;
                out.append(r);
            }
            return out;
        },
        R"doc(Every Vulkan device as a dict (the keys of `quatvk devices --json`): index, name, type,
api, suitable, rejected (why not suitable), limits, unifiedMemory, chosen (the device
Context() would pick). Raises NoLoaderError without a Vulkan loader.)doc");

    m.def(
        "validate",
        [](std::size_t n, std::uint64_t seed, const py::object& ctx) {
            auto c = resolve(ctx);
            if (c->cpu())
                throw py::value_error(
                    "validate: compares a Vulkan device with the CPU reference; Context('cpu') has no device");
            std::vector<ValidationRow> rows;
            if (n < 1) throw py::value_error("validate: n must be at least 1");
            {
                NoGil nogil;
                rows = quatvk::validate(c->gpu(), {n, seed});
            }
            py::list out;
            for (const auto& r : rows) {
                py::dict d;
                d["op"] = r.op;
                d["n"] = r.n;
                d["max_error"] = r.maxError;
                d["tolerance"] = r.tolerance;
                d["pass"] = r.pass;
                d["worst"] = r.worst;
                out.append(d);
            }
            return out;
        },
        py::arg("n") = 4096, py::arg("seed") = 1, py::kw_only(), py::arg("ctx") = py::none(),
        R"doc(Runs every GPU operation against the double CPU reference on random and edge-case inputs
(as `quatvk validate`): n random items per operation plus the edge cases. Returns a list of
dicts: op, n, max_error, tolerance, pass, worst.)doc");

    m.def(
        "_check_offsets",
        [](const py::object& offsets, std::size_t total, const std::string& fn, const std::string& name) {
            const auto off = offsetsInput(offsets, fn, name, total);
            py::array_t<std::int64_t> a(py::ssize_t(off.size()));
            std::copy(off.begin(), off.end(), a.mutable_data());
            return a;
        },
        py::arg("offsets"), py::arg("total"), py::arg("fn"), py::arg("name") = "offsets",
        "The CSR offsets check of align_groups, mean_groups and the tracks calls (ValueError with their message), for\n"
        "callers that cut groups before calling them (quatvk.dask): the offsets as int64.");
    m.def(
        "_validation_messages", [] { return gValidationMessages.load(); },
        "Validation-layer messages seen by every Context of this process so far.");
    auto resetDefault = [] {
        std::shared_ptr<QvkContext> old;
        {
            std::lock_guard lock(gDefaultMutex);
            old = std::move(gDefault);
            gDefault.reset();
        }
        if (old && old->pid() != ::getpid()) {  // inherited through fork: never destroyed here
            new std::shared_ptr<QvkContext>(std::move(old));
            return;
        }
        NoGil nogil;
        old.reset();
    };
    m.def("_reset_default_context", resetDefault,
          "Destroys the per-process default context (a later call creates a new one).");
    // At exit: first no thread inside a library call (see NoGil), then the default context goes.
    py::module_::import("atexit").attr("register")(py::cpp_function([resetDefault] {
        waitForCallsAtExit();
        resetDefault();
    }));
    // A forked child has only the forking thread, which is never inside a call (it held the GIL).
    ::pthread_atfork(nullptr, nullptr, [] { gCallsInFlight = 0; });
    m.def(
        "_debug_last_call",
        [] {
            py::dict d;
            d["pointers"] = lastCall().pointers;
            d["converted"] = lastCall().converted;
            d["value_checks"] = std::string(lastCall().valueChecks);
            return d;
        },
        "Debug hook: the data addresses the last call on this thread handed to the library, how many inputs it "
        "converted (copied), "
        "and for slerp / nlerp when the value checks ran ('before', 'after', 'skipped').");

    bindMrp(m);
    bindOps(m);
    bindAlign(m);
    bindTracks(m);

    // pybind11 lets cls.__new__(cls) make an instance without its C++ object, whose first use
    // reads uninitialised memory. Context.__new__ therefore makes a whole Context (with the
    // arguments of Context(...); pybind11 ignores the __init__ that follows), and the classes
    // that only the library's calls return refuse __new__.
    py::object instanceNew =
        py::reinterpret_borrow<py::object>(reinterpret_cast<PyObject*>(py::detail::get_internals().instance_base))
            .attr("__new__");
    py::object context = m.attr("Context");
    py::object contextInit = context.attr("__init__");
    context.attr("__new__") = py::staticmethod(py::cpp_function(
        [instanceNew, context, contextInit](const py::object& cls, const py::args& args, const py::kwargs& kwargs) {
            if (!PyType_Check(cls.ptr()) || !PyType_IsSubtype(reinterpret_cast<PyTypeObject*>(cls.ptr()),
                                                              reinterpret_cast<PyTypeObject*>(context.ptr())))
                throw py::type_error("Context.__new__(X): X must be quatvk.Context or a subclass");
            py::object self = instanceNew(cls);
            contextInit(self, *args, **kwargs);
            return self;
        },
        py::name("__new__")));
    for (const char* name : {"AlignResult", "MeanResult", "RotationSplines"}) {
        std::string cls = name;
        std::string msg = "quatvk." + cls + " objects cannot be created directly; they are returned by " +
                          (cls == "AlignResult"  ? "quatvk.align"
                           : cls == "MeanResult" ? "quatvk.mean"
                                                 : "quatvk.fit_rotation_splines");
        m.attr(name).attr("__new__") = py::staticmethod(
            py::cpp_function([msg](const py::args&, const py::kwargs&) -> py::object { throw py::type_error(msg); },
                             py::name("__new__")));
    }
}
