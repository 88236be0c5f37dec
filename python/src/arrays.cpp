// Arrays in and out of the library calls: numpy inputs as float32 views (copied only when they
// must be), the value checks that name the first bad element, and the output pool.
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <type_traits>
#include <vector>

#include <sys/mman.h>
#include <unistd.h>

#include "bind.hpp"
#include "common/parallel.hpp"

namespace quatvk::py_bind {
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

// float64 inputs of at least this many numbers are cast to float32 on the host's cores.
constexpr std::size_t kParallelCastMin = std::size_t(1) << 18;

/// obj as a C-contiguous aligned array of T; *finite is set where the conversion saw every value
/// finite on the way (the parallel float64 cast), else left alone.
template <class T>
py::array asArray(const py::handle& obj, const std::string& fn, const std::string& name, bool* finite = nullptr) {
    using Exact = py::array_t<T, py::array::c_style>;
    constexpr int kAligned = py::detail::npy_api::NPY_ARRAY_ALIGNED_;
    if (py::isinstance<Exact>(obj)) {
        auto a = py::reinterpret_borrow<py::array>(obj);
        if (a.flags() & kAligned) return a;
    }
    if constexpr (std::is_same_v<T, float>) {
        // A large C-contiguous float64 array (what scipy users pass): cast on the host's cores, the
        // values numpy's astype(float32) gives (round to nearest; beyond float32's range +-inf, as
        // numpy's cast, refused later by the value checks).
        if (py::isinstance<py::array_t<double, py::array::c_style>>(obj)) {
            auto src = py::reinterpret_borrow<py::array>(obj);
            const auto count = std::size_t(src.size());
            if ((src.flags() & kAligned) && count >= kParallelCastMin) {
                // (from the output pool: paged in already where a block is reused)
                py::array_t<float> out = pooledFloats(std::vector<py::ssize_t>(src.shape(), src.shape() + src.ndim()));
                const double* from = static_cast<const double*>(src.data());
                float* to = out.mutable_data();
                std::atomic<bool> anyBad{false};
                detail::parallelFor(count, kParallelCastMin, [&](std::size_t b, std::size_t e) {
                    std::uint32_t bad = 0;  // a NaN or infinity among the cast values
                    for (std::size_t i = b; i < e; ++i) {
                        const double v = from[i];
                        to[i] = std::fabs(v) <= double(std::numeric_limits<float>::max()) || std::isnan(v)
                                    ? float(v)
                                    : (v > 0 ? std::numeric_limits<float>::infinity()
                                             : -std::numeric_limits<float>::infinity());
                        bad |= std::uint32_t(!std::isfinite(to[i]));
                    }
                    if (bad) anyBad = true;
                });
                if (finite && !anyBad) *finite = true;
                lastCall().converted++;
                return out;
            }
        }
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
    in.arr = asArray<float>(obj, fn, name, &in.finite);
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
    if (in.finite) return;  // seen while casting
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
    return pooledFloats(shape);
}

py::array_t<float> pooledFloats(const std::vector<py::ssize_t>& shape) {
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

void scaleInPlace(py::array& a, double k) {
    float* d = static_cast<float*>(a.mutable_data());
    for (py::ssize_t i = 0; i < a.size(); ++i) d[i] = float(double(d[i]) * k);
}

py::array_t<bool> gimbalOutput(const In& a) {
    static_assert(sizeof(bool) == 1);  // written through a uint8_t span
    std::vector<py::ssize_t> shape;
    if (!a.single) shape.push_back(py::ssize_t(a.n));
    return py::array_t<bool>(shape);
}

}  // namespace quatvk::py_bind
