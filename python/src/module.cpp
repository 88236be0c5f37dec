// The extension module quatvk._quatvk: contexts, devices, errors, validate(); the bindings of the
// operations are in ops.cpp, align.cpp and tracks.cpp, array handling in arrays.cpp.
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
    bindPose(m);
    bindPoseMotion(m);
    bindOps(m);
    bindAlign(m);
    bindAlignRansac(m);
    bindAlignRobust(m);
    bindTracks(m);
    bindRigidTracks(m);
    bindSymmetry(m);
    bindDavenport(m);
    bindSkin(m);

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
    for (const char* name : {"AlignResult", "MeanResult", "RotationSplines", "RansacResult"}) {
        std::string cls = name;
        std::string msg = "quatvk." + cls + " objects cannot be created directly; they are returned by " +
                          (cls == "AlignResult"    ? "quatvk.align"
                           : cls == "RansacResult" ? "quatvk.align_ransac"
                           : cls == "MeanResult"   ? "quatvk.mean"
                                                   : "quatvk.fit_rotation_splines");
        m.attr(name).attr("__new__") = py::staticmethod(
            py::cpp_function([msg](const py::args&, const py::kwargs&) -> py::object { throw py::type_error(msg); },
                             py::name("__new__")));
    }
}
