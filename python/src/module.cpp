// The extension module quatvk._quatvk: contexts, devices, errors, input handling, validate().
#include <pybind11/stl.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>

#include <unistd.h>

#include "bind.hpp"
#include "quatvk/validate.hpp"

namespace quatvk::py_bind {

std::atomic<std::uint64_t> gValidationMessages{0};

// ---- contexts ---------------------------------------------------------------------------------------

QvkContext::QvkContext(const std::string& spec) : spec_(spec), pid_(::getpid()) {
    if (spec == "cpu") {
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
        py::gil_scoped_release nogil;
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

template <class T> py::array asArray(const py::handle& obj, const std::string& fn, const std::string& name) {
    using Exact = py::array_t<T, py::array::c_style>;
    constexpr int kAligned = py::detail::npy_api::NPY_ARRAY_ALIGNED_;
    if (py::isinstance<Exact>(obj)) {
        auto a = py::reinterpret_borrow<py::array>(obj);
        if (a.flags() & kAligned) return a;
    }
    // Converted once: float64 or other dtypes, non-contiguous or misaligned arrays, lists.
    py::array a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(obj);
    if (!a) throw InvalidArgument(fn + ": " + name + " is not a numeric array");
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
            if (!((nd == 1 || nd == 2) && a.shape(nd - 1) == 4)) throw bad(item == Item::quat ? "(4,) or (N, 4)" : "(4,) or (N, 4) [x, y, z, angle]");
            in.single = nd == 1;
            in.n = nd == 1 ? 1 : std::size_t(a.shape(0));
            break;
        case Item::vec3:
            if (!((nd == 1 || nd == 2) && a.shape(nd - 1) == 3)) throw bad("(3,) or (N, 3)");
            in.single = nd == 1;
            in.n = nd == 1 ? 1 : std::size_t(a.shape(0));
            break;
        case Item::mat3:
            if (!((nd == 2 || nd == 3) && a.shape(nd - 1) == 3 && a.shape(nd - 2) == 3)) throw bad("(3, 3) or (N, 3, 3)");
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
    if (in.arr.ndim() != 1) throw InvalidArgument(fn + ": " + name + " must have shape (N,), got " + shapeString(in.arr));
    in.n = std::size_t(in.arr.shape(0));
    in.ptr = in.arr.data();
    lastCall().pointers.push_back(reinterpret_cast<std::uintptr_t>(in.ptr));
    return in;
}

std::vector<std::uint32_t> offsetsInput(const py::handle& obj, const std::string& fn, const std::string& name,
                                        std::size_t total) {
    py::array any = py::array::ensure(obj);
    if (!any || any.ndim() != 1 || any.shape(0) < 1)
        throw InvalidArgument(fn + ": " + name + " must be a 1-D integer array of groups + 1 offsets (CSR), starting at 0");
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
        throw InvalidArgument(fn + ": " + name + " ends at " + std::to_string(out.back()) + ", expected " + std::to_string(total) +
                              " (the number of items)");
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

void checkQuats(const In& in, const std::string& fn) {
    const float* d = static_cast<const float*>(in.ptr);
    for (std::size_t i = 0; i < in.n; ++i) {
        const float* q = d + 4 * i;
        const double n2 = double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3];
        if (!std::isfinite(n2) || n2 == 0.0)
            throw InvalidArgument(fn + ": " + where(in, i) + " = " + fmt(q, 4) +
                                  ": quaternion (x, y, z, w) has zero or non-finite norm; it is not a rotation");
    }
}

void checkFinite(const In& in, const std::string& fn) {
    const float* d = static_cast<const float*>(in.ptr);
    const int w = widthOf(in);
    for (std::size_t i = 0; i < in.n; ++i)
        for (int k = 0; k < w; ++k)
            if (!std::isfinite(d[std::size_t(w) * i + std::size_t(k)]))
                throw InvalidArgument(fn + ": " + where(in, i) + " = " + fmt(d + std::size_t(w) * i, w) + ": NaN or infinity");
}

void checkMatrices(const In& in, const std::string& fn) {
    checkFinite(in, fn);
    const float* d = static_cast<const float*>(in.ptr);
    for (std::size_t i = 0; i < in.n; ++i) {
        double m[9];
        for (int k = 0; k < 9; ++k) m[k] = d[9 * i + std::size_t(k)];
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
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

py::array_t<float> output(bool single, std::size_t n, std::vector<py::ssize_t> item) {
    std::vector<py::ssize_t> shape;
    if (!single) shape.push_back(py::ssize_t(n));
    shape.insert(shape.end(), item.begin(), item.end());
    return py::array_t<float>(shape);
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
        for (const In* e : ins) msg += " " + e->name + " (" + (e->single ? std::string("one") : std::to_string(e->n)) + ")";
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
    return r;
}

}  // namespace

}  // namespace quatvk::py_bind

namespace py = pybind11;
using namespace quatvk;
using namespace quatvk::py_bind;

PYBIND11_MODULE(_quatvk, m) {
    m.doc() = "quatvk: batched quaternion math on Vulkan compute shaders (the compiled core of the quatvk package)";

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
    device=None: the same choice as the quatvk CLI: $QUATVK_DEVICE if set, else the best
    device (discrete > integrated > virtual > CPU such as lavapipe).
    A str: "cpu" for the CPU reference (quatvk::cpu: float32 data, double arithmetic, no
    Vulkan), else a case-insensitive substring of the device name, or a decimal index.
    An int: the index in quatvk.devices().
With QUATVK_VALIDATION=1 the Khronos validation layer is on and every message is printed to
stderr and counted (quatvk._quatvk._validation_messages()).

A Context may be shared by Python threads (calls release the GIL and run concurrently). It
cannot be used in a process forked from the one that created it (VulkanError): create one after
the fork. Raises NoDeviceError / NoLoaderError (subclasses of VulkanError).)doc")
        .def(py::init([](const py::object& device) {
                 std::string spec;
                 if (device.is_none()) spec = "";
                 else if (py::isinstance<py::bool_>(device)) throw py::type_error("device must be None, a str or an int");
                 else if (py::isinstance<py::int_>(device)) {
                     long long i = device.cast<long long>();
                     if (i < 0) throw py::value_error("device index must be >= 0");
                     spec = std::to_string(i);
                 } else if (py::isinstance<py::str>(device)) {
                     spec = device.cast<std::string>();
                     if (spec.empty()) throw py::value_error("device name must not be empty (use None for the default)");
                 } else throw py::type_error("device must be None, a str or an int");
                 py::gil_scoped_release nogil;
                 return std::make_shared<QvkContext>(spec);
             }),
             py::arg("device") = py::none())
        .def_property_readonly("device", [](QvkContext& c) -> py::dict {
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
        }, "The device as a dict, with the keys of `quatvk devices --json` (index, name, type, ...).")
        .def_property_readonly("is_cpu", &QvkContext::cpu, "True for Context(\"cpu\"), the CPU reference.")
        .def_property_readonly("direct_mapping", [](QvkContext& c) { return c.cpu() || c.gpu().directMapping(); },
                               "Whether buffers live in host-visible memory (unified memory: no staging copies).")
        .def_property_readonly("last_submits", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().lastSubmits(); },
                               "Queue submissions of the last operation on this context (any thread).")
        .def_property_readonly("last_dispatches", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().lastDispatches(); },
                               "Compute dispatches of the last operation on this context (any thread).")
        .def_property_readonly("validation_errors", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().validationErrors(); })
        .def_property_readonly("validation_warnings", [](QvkContext& c) -> std::uint64_t { return c.cpu() ? 0 : c.gpu().validationWarnings(); })
        .def("__repr__", [](QvkContext& c) {
            return c.cpu() ? std::string("quatvk.Context('cpu')") : "quatvk.Context(" + c.gpu().device().name + ")";
        });

    m.def("devices", [] {
        std::vector<DeviceInfo> devs;
        std::string chosen;
        {
            py::gil_scoped_release nogil;
            devs = Context::enumerate();
            try {
                QvkContext probe("");
                chosen = probe.gpu().device().name;
            } catch (const NoDeviceError&) {
            }
        }
        py::list out;
        for (const auto& d : devs) {
            py::dict r = deviceDict(d);
            r["chosen"] = d.name == chosen;
            out.append(r);
        }
        return out;
    }, R"doc(Every Vulkan device as a dict (the keys of `quatvk devices --json`): index, name, type,
api, suitable, rejected (why not suitable), limits, unifiedMemory, chosen (the device
Context() would pick). Raises NoLoaderError without a Vulkan loader.)doc");

    m.def("validate", [](std::size_t n, std::uint64_t seed, const py::object& ctx) {
        auto c = resolve(ctx);
        if (c->cpu()) throw py::value_error("validate: compares a Vulkan device with the CPU reference; Context('cpu') has no device");
        std::vector<ValidationRow> rows;
        if (n < 1) throw py::value_error("validate: n must be at least 1");
        {
            py::gil_scoped_release nogil;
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
    }, py::arg("n") = 4096, py::arg("seed") = 1, py::kw_only(), py::arg("ctx") = py::none(),
       R"doc(Runs every GPU operation against the double CPU reference on random and edge-case inputs
(as `quatvk validate`): n random items per operation plus the edge cases. Returns a list of
dicts: op, n, max_error, tolerance, pass, worst.)doc");

    m.def("_validation_messages", [] { return gValidationMessages.load(); },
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
        py::gil_scoped_release nogil;
        old.reset();
    };
    m.def("_reset_default_context", resetDefault, "Destroys the per-process default context (a later call creates a new one).");
    py::module_::import("atexit").attr("register")(py::cpp_function(resetDefault));
    m.def("_debug_last_call", [] {
        py::dict d;
        d["pointers"] = lastCall().pointers;
        d["converted"] = lastCall().converted;
        return d;
    }, "Debug hook: the data addresses the last call on this thread handed to the library, and how many inputs it converted (copied).");

    bindOps(m);
    bindAlign(m);
    bindTracks(m);
}
