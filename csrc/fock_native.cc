// hybridcv native CPU kernel: a whole sequence of Fock-basis gates applied to a batch of kets in
// one XLA FFI call, and its backward pass (docs/kernel.md).
//
// Handlers (registered from Python by hybridcv.fock.native):
//   hybridcv_fock_apply(ket, *gates) -> ket'
//   hybridcv_fock_apply_vjp(ket, ket'_bar, *gates) -> (ket_bar, *gate_bars)
// Attributes: n_modes, cutoff, batch (the innermost batch B of the ket), threads (0 = one per
// CPU this process may run on), tape_mb (per-thread memory for the backward tape), and one entry
// per gate in the int64 arrays kinds (0 matrix (D,D), 1 diagonal (D,), 2 photon-number blocks
// (2D-1,D,D), 3 a (D,D) matrix that couples only photon numbers of equal parity), mode_a,
// mode_b (-1 for one-mode gates), per_sample (0/1).
//
// Shapes: the ket is (..., B, D, ..., D) with any leading (vmapped) axes: N samples in O = N / B
// groups. A shared gate has O copies (one per group, leading axes (..., 1, core)); a per-sample
// gate has N (leading axes (..., B, core)). jax.ffi.ffi_call(..., vmap_method="broadcast_all")
// gives exactly this under vmap, so a seed ensemble is one call.
//
// Work: the samples of each group are cut into tiles of W lanes (batch innermost, split complex;
// tile_ops.h); tiles are independent through the whole circuit, so threads take whole tiles and
// never meet between gates. The backward pass recomputes each tile's forward states (stored per
// tile; checkpointed every k gates when the tile's tape exceeds tape_mb) instead of receiving a
// tape from XLA, so its memory is per thread, not per batch.
//
// Instruction sets: the per-tile code is compiled once per x86-64 level and picked at run time
// (section "instruction sets" below); the rest is compiled for the build's baseline, which is
// recorded in the file for hybridcv.fock.native to check before it imports the module.

#include <Python.h>

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "plan.h"
#include "build_record.h"
#include "worker_pool.h"

// ---- instruction sets ---------------------------------------------------------------------------
// All the kernel's time is spent in the per-tile code (tile_ops.h: the gates' arithmetic,
// tile_pass.h: one tile through the circuit). It is compiled once per instruction set, each copy
// in its own namespace:
//   isa_base  the build's baseline: -march=x86-64-v2 by default (SSE4.2, no AVX), whatever
//             HYBRIDCV_NATIVE_FLAGS gives, or the compiler's default on other architectures;
//   isa_v3    x86-64-v3: AVX2, FMA, BMI2 (Intel Haswell, AMD Zen 1 and later);
//   isa_v4    x86-64-v4: AVX-512 F/CD/BW/DQ/VL with 512-bit vectors preferred (Intel
//             Skylake-X and later server parts, AMD Zen 4 and later),
// the last two under `#pragma GCC target` (GCC 12 or newer on x86-64, which knows the x86-64
// levels in both the pragma and __builtin_cpu_supports). Only code *defined* inside a pragma
// region gets its instruction set: the standard library templates the copies call are defined
// earlier, so they stay baseline code and no AVX instruction can leak into an instantiation that
// the baseline path shares. Everything outside the namespaces (plans, threads, handlers, the
// module) is baseline code. A call runs the copy of `code_path()`: the best level that
// __builtin_cpu_supports finds (it checks the OS has enabled the registers too), or a lower one
// chosen by `select_code_path` (from Python: HYBRIDCV_NATIVE_ISA). HCV_X86_DISPATCH (plan.h)
// says whether the two copies are compiled in. The baseline copy is here; the other two are in
// isa_copies.cc, a translation unit of its own that the build compiles beside this one.

namespace hcv {
namespace {
namespace isa_base {
#include "tile_ops.h"
#include "tile_pass.h"
}  // namespace isa_base
}  // namespace
}  // namespace hcv

#if HCV_X86_DISPATCH
// The x86-64-v3 and v4 copies, defined (and instantiated for the tile widths below) in
// isa_copies.cc under their `#pragma GCC target`.
#define HCV_DECLARE_COPY(ns)                                                                    \
  namespace hcv {                                                                               \
  namespace ns {                                                                                \
  template <typename T, int W>                                                                  \
  void forward_tile(const Plan& P, int64_t t, const std::complex<T>* ket, std::complex<T>* out); \
  template <typename T, int W>                                                                  \
  void backward_tile(const Plan& P, int64_t t, const std::complex<T>* ket,                      \
                     const std::complex<T>* ct_out, std::complex<T>* ct_ket, double* part,      \
                     int64_t seg);                                                              \
  }                                                                                             \
  }
HCV_DECLARE_COPY(isa_v3)
HCV_DECLARE_COPY(isa_v4)
#undef HCV_DECLARE_COPY
#endif

namespace hcv {
namespace {

enum CodePath : int { kBaseline = 0, kV3 = 1, kV4 = 2 };
constexpr const char* kPathNames[] = {"baseline", "x86-64-v3", "x86-64-v4"};
constexpr int kNumPaths = HCV_X86_DISPATCH ? 3 : 1;  // the copies compiled in

// The best compiled copy this CPU (and its OS) can run.
int best_code_path() {
#if HCV_X86_DISPATCH
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) return kV4;
  if (__builtin_cpu_supports("x86-64-v3")) return kV3;
#endif
  return kBaseline;
}

std::atomic<int>& code_path() {
  static std::atomic<int> path{best_code_path()};
  return path;
}

template <typename T, int W>
void forward_tile(int path, const Plan& P, int64_t t, const std::complex<T>* ket,
                  std::complex<T>* out) {
  switch (path) {
#if HCV_X86_DISPATCH
    case kV4: return isa_v4::forward_tile<T, W>(P, t, ket, out);
    case kV3: return isa_v3::forward_tile<T, W>(P, t, ket, out);
#endif
    default: return isa_base::forward_tile<T, W>(P, t, ket, out);
  }
}

template <typename T, int W>
void backward_tile(int path, const Plan& P, int64_t t, const std::complex<T>* ket,
                   const std::complex<T>* ct_out, std::complex<T>* ct_ket, double* part,
                   int64_t seg) {
  switch (path) {
#if HCV_X86_DISPATCH
    case kV4: return isa_v4::backward_tile<T, W>(P, t, ket, ct_out, ct_ket, part, seg);
    case kV3: return isa_v3::backward_tile<T, W>(P, t, ket, ct_out, ct_ket, part, seg);
#endif
    default: return isa_base::backward_tile<T, W>(P, t, ket, ct_out, ct_ket, part, seg);
  }
}

// ---- threads ------------------------------------------------------------------------------------
// Tiles are independent, so each thread of the worker pool (worker_pool.h) takes one contiguous
// range of tiles and the threads never meet between gates.

// Threads for this call: `threads` (0 = one per CPU this process may run on, usable_cpus()),
// never more than those CPUs, at most one per tile, one when the call is too small to be worth
// waking a thread (a few microseconds of work). hybridcv.fock.native passes 1 by default in a
// pytest-xdist or Dask worker, whose siblings share the CPUs (docs/kernel.md).
int plan_threads(const Plan& P, int threads) {
  const int64_t hw = usable_cpus();
  int64_t want = threads > 0 ? std::min<int64_t>(threads, hw) : hw;
  want = std::min<int64_t>(want, P.ntiles);
  if (P.work < 4e6) want = 1;
  return static_cast<int>(std::max<int64_t>(want, 1));
}

template <typename F>
void run_tiles(const Plan& P, int nthreads, F&& body) {
  const int64_t ntiles = P.ntiles;
  if (nthreads <= 1) {
    for (int64_t t = 0; t < ntiles; ++t) body(t, 0);
    return;
  }
  const std::function<void(int)> share = [&](int r) {
    for (int64_t t = ntiles * r / nthreads; t < ntiles * (r + 1) / nthreads; ++t) body(t, r);
  };
  WorkerPool::get().run(nthreads, share);
}

// ---- handlers ----------------------------------------------------------------------------------
template <typename T, int SW, int BW>
ffi::Error apply_impl(Plan& P, const ffi::AnyBuffer& ket,
                      ffi::RemainingArgs& gates, ffi::AnyBuffer out, int threads) {
  const auto dt = ket.element_type();
  for (size_t g = 0; g < P.gates.size(); ++g) {
    auto buf = gates.get<ffi::AnyBuffer>(g);
    if (buf.has_error()) return buf.error();
    if (auto e = check_gate_buffer(P, g, *buf, dt); e.failure()) return e;
    P.gates[g].data = buf->untyped_data();
  }
  const auto* in = static_cast<const std::complex<T>*>(ket.untyped_data());
  auto* o = static_cast<std::complex<T>*>(out.untyped_data());
  const int nthreads = plan_threads(P, threads);
  const int path = code_path().load(std::memory_order_relaxed);
  if (P.W == SW)
    run_tiles(P, nthreads, [&](int64_t t, int) { forward_tile<T, SW>(path, P, t, in, o); });
  else
    run_tiles(P, nthreads, [&](int64_t t, int) { forward_tile<T, BW>(path, P, t, in, o); });
  return ffi::Error::Success();
}

int64_t segment_length(const Plan& P, int64_t tape_mb, size_t real_size) {
  const int64_t G = static_cast<int64_t>(P.gates.size());
  const double tile = static_cast<double>(P.dim) * 2 * P.W * real_size;
  const double budget = static_cast<double>(std::max<int64_t>(tape_mb, 1)) * 1024 * 1024;
  if (G <= 1 || G * tile <= budget) return std::max<int64_t>(G, 1);
  return std::max<int64_t>(1, static_cast<int64_t>(std::ceil(std::sqrt(static_cast<double>(G)))));
}

template <typename T, int SW, int BW>
ffi::Error vjp_impl(Plan& P, const ffi::AnyBuffer& ket,
                    const ffi::AnyBuffer& ct_out, ffi::RemainingArgs& gates,
                    ffi::AnyBuffer ct_ket, ffi::RemainingRets& ct_gates, int threads,
                    int64_t tape_mb) {
  const auto dt = ket.element_type();
  if (ct_out.element_type() != dt || ct_out.element_count() != ket.element_count())
    return invalid("output cotangent differs from the ket in shape or dtype");
  if (ct_gates.size() != P.gates.size()) return invalid("one cotangent per gate expected");
  for (size_t g = 0; g < P.gates.size(); ++g) {
    auto buf = gates.get<ffi::AnyBuffer>(g);
    if (buf.has_error()) return buf.error();
    if (auto e = check_gate_buffer(P, g, *buf, dt); e.failure()) return e;
    auto ct = ct_gates.get<ffi::AnyBuffer>(g);
    if (ct.has_error()) return ct.error();
    if ((*ct)->element_count() != buf->element_count()) return invalid("gate cotangent size");
    P.gates[g].data = buf->untyped_data();
    P.gates[g].ct = (*ct)->untyped_data();
  }
  const int slots = plan_threads(P, threads);
  std::vector<double> part(static_cast<size_t>(std::max<int64_t>(P.part_size, 1)) * slots, 0.0);
  const int64_t seg = segment_length(P, tape_mb, sizeof(T));
  const auto* in = static_cast<const std::complex<T>*>(ket.untyped_data());
  const auto* cto = static_cast<const std::complex<T>*>(ct_out.untyped_data());
  auto* cti = static_cast<std::complex<T>*>(ct_ket.untyped_data());
  const size_t stride = static_cast<size_t>(std::max<int64_t>(P.part_size, 1));
  const int path = code_path().load(std::memory_order_relaxed);
  auto body = [&](int64_t t, int slot) {  // one partial-sum slot per thread range
    double* my = part.data() + stride * slot;
    if (P.W == SW) backward_tile<T, SW>(path, P, t, in, cto, cti, my, seg);
    else backward_tile<T, BW>(path, P, t, in, cto, cti, my, seg);
  };
  run_tiles(P, slots, body);
  for (const GateDesc& d : P.gates) {
    if (d.ps) continue;
    for (int64_t i = 0; i < P.O * d.core; ++i) {
      double re = 0, im = 0;
      for (int s = 0; s < slots; ++s) {
        re += part[stride * s + d.part_off + 2 * i];
        im += part[stride * s + d.part_off + 2 * i + 1];
      }
      if (d.real) static_cast<T*>(d.ct)[i] = static_cast<T>(re);
      else static_cast<std::complex<T>*>(d.ct)[i] = {static_cast<T>(re), static_cast<T>(im)};
    }
  }
  return ffi::Error::Success();
}

// Denormal floats cost ~100 cycles per operation on x86 and carry no information at the
// amplitudes this kernel handles; flush them to zero for the duration of a call, as XLA:CPU does.
struct FlushDenormals {
#if defined(__SSE__)
  unsigned int saved = _mm_getcsr();
  FlushDenormals() { _mm_setcsr(saved | 0x8040); }  // FTZ | DAZ
  ~FlushDenormals() { _mm_setcsr(saved); }
#endif
};

ffi::Error Apply(ffi::AnyBuffer ket, ffi::RemainingArgs gates,
                 ffi::Result<ffi::AnyBuffer> out, int64_t n_modes, int64_t cutoff, int64_t batch,
                 int64_t threads, int64_t tape_mb, ffi::Span<const int64_t> kinds,
                 ffi::Span<const int64_t> mode_a, ffi::Span<const int64_t> mode_b,
                 ffi::Span<const int64_t> per_sample) {
  (void)tape_mb;
  FlushDenormals ftz;
  Plan P;
  const auto dt = ket.element_type();
  if (dt == ffi::DataType::C64) {
    if (auto e = cached_plan(P, dt, ket, n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample,
                           gates.size(), 4, 16);
        e.failure())
      return e;
    return apply_impl<float, 4, 16>(P, ket, gates, *out, static_cast<int>(threads));
  }
  if (dt == ffi::DataType::C128) {
    if (auto e = cached_plan(P, dt, ket, n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample,
                           gates.size(), 2, 8);
        e.failure())
      return e;
    return apply_impl<double, 2, 8>(P, ket, gates, *out, static_cast<int>(threads));
  }
  return invalid("the ket must be complex64 or complex128");
}

ffi::Error ApplyVjp(ffi::AnyBuffer ket, ffi::AnyBuffer ct_out,
                    ffi::RemainingArgs gates, ffi::Result<ffi::AnyBuffer> ct_ket,
                    ffi::RemainingRets ct_gates, int64_t n_modes, int64_t cutoff, int64_t batch,
                    int64_t threads, int64_t tape_mb, ffi::Span<const int64_t> kinds,
                    ffi::Span<const int64_t> mode_a, ffi::Span<const int64_t> mode_b,
                    ffi::Span<const int64_t> per_sample) {
  FlushDenormals ftz;
  Plan P;
  const auto dt = ket.element_type();
  if (dt == ffi::DataType::C64) {
    if (auto e = cached_plan(P, dt, ket, n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample,
                           gates.size(), 4, 16);
        e.failure())
      return e;
    return vjp_impl<float, 4, 16>(P, ket, ct_out, gates, *ct_ket, ct_gates,
                                  static_cast<int>(threads), tape_mb);
  }
  if (dt == ffi::DataType::C128) {
    if (auto e = cached_plan(P, dt, ket, n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample,
                           gates.size(), 2, 8);
        e.failure())
      return e;
    return vjp_impl<double, 2, 8>(P, ket, ct_out, gates, *ct_ket, ct_gates,
                                  static_cast<int>(threads), tape_mb);
  }
  return invalid("the ket must be complex64 or complex128");
}

}  // namespace
}  // namespace hcv

XLA_FFI_DEFINE_HANDLER_SYMBOL(HybridcvFockApply, hcv::Apply,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::AnyBuffer>()
                                  .RemainingArgs()
                                  .Ret<ffi::AnyBuffer>()
                                  .Attr<int64_t>("n_modes")
                                  .Attr<int64_t>("cutoff")
                                  .Attr<int64_t>("batch")
                                  .Attr<int64_t>("threads")
                                  .Attr<int64_t>("tape_mb")
                                  .Attr<ffi::Span<const int64_t>>("kinds")
                                  .Attr<ffi::Span<const int64_t>>("mode_a")
                                  .Attr<ffi::Span<const int64_t>>("mode_b")
                                  .Attr<ffi::Span<const int64_t>>("per_sample"));

XLA_FFI_DEFINE_HANDLER_SYMBOL(HybridcvFockApplyVjp, hcv::ApplyVjp,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::AnyBuffer>()
                                  .Arg<ffi::AnyBuffer>()
                                  .RemainingArgs()
                                  .Ret<ffi::AnyBuffer>()
                                  .RemainingRets()
                                  .Attr<int64_t>("n_modes")
                                  .Attr<int64_t>("cutoff")
                                  .Attr<int64_t>("batch")
                                  .Attr<int64_t>("threads")
                                  .Attr<int64_t>("tape_mb")
                                  .Attr<ffi::Span<const int64_t>>("kinds")
                                  .Attr<ffi::Span<const int64_t>>("mode_a")
                                  .Attr<ffi::Span<const int64_t>>("mode_b")
                                  .Attr<ffi::Span<const int64_t>>("per_sample"));

// ---- the Python module: capsules for jax.ffi.register_ffi_target ---------------------------------
namespace {

PyObject* capsule(void* fn) { return PyCapsule_New(fn, nullptr, nullptr); }

PyObject* registrations(PyObject*, PyObject*) {
  PyObject* d = PyDict_New();
  if (!d) return nullptr;
  PyObject* a = capsule(reinterpret_cast<void*>(&HybridcvFockApply));
  PyObject* v = capsule(reinterpret_cast<void*>(&HybridcvFockApplyVjp));
  if (!a || !v || PyDict_SetItemString(d, "hybridcv_fock_apply", a) < 0 ||
      PyDict_SetItemString(d, "hybridcv_fock_apply_vjp", v) < 0) {
    Py_XDECREF(a);
    Py_XDECREF(v);
    Py_DECREF(d);
    return nullptr;
  }
  Py_DECREF(a);
  Py_DECREF(v);
  return d;
}

PyObject* build_record(PyObject*, PyObject*) { return PyUnicode_FromString(hcv::kBuildRecord); }

PyObject* code_paths(PyObject*, PyObject*) {
  PyObject* t = PyTuple_New(hcv::kNumPaths);
  if (!t) return nullptr;
  for (int i = 0; i < hcv::kNumPaths; ++i) {
    PyObject* name = PyUnicode_FromString(hcv::kPathNames[i]);
    if (!name) {
      Py_DECREF(t);
      return nullptr;
    }
    PyTuple_SET_ITEM(t, i, name);
  }
  return t;
}

PyObject* cpu_code_path(PyObject*, PyObject*) {
  return PyUnicode_FromString(hcv::kPathNames[hcv::best_code_path()]);
}

PyObject* code_path(PyObject*, PyObject*) {
  return PyUnicode_FromString(hcv::kPathNames[hcv::code_path().load()]);
}

PyObject* select_code_path(PyObject*, PyObject* arg) {
  const char* want = PyUnicode_AsUTF8(arg);
  if (!want) return nullptr;
  const int best = hcv::best_code_path();
  for (int i = 0; i < hcv::kNumPaths; ++i) {
    if (std::strcmp(want, hcv::kPathNames[i]) != 0) continue;
    if (i > best) {
      PyErr_Format(PyExc_ValueError, "this CPU cannot run the %s code path (its best is %s)",
                   want, hcv::kPathNames[best]);
      return nullptr;
    }
    hcv::code_path().store(i);
    return PyUnicode_FromString(want);
  }
  PyErr_Format(PyExc_ValueError, "no %s code path in this build (it has: %s)", want,
               HCV_CODE_PATHS);
  return nullptr;
}

// The gate kinds this build implements: name -> (code, core axes of its array, modes), the
// table hybridcv.fock.gate_kinds holds; hybridcv.fock.native refuses a build whose table differs.
struct KindRow {
  const char* name;
  int64_t code, core_axes, modes;
};
constexpr KindRow kKindTable[] = {
    {"matrix", hcv::kMatrix, 2, 1},
    {"diag", hcv::kDiag, 1, 1},
    {"blocks", hcv::kBlocks, 3, 2},
    {"parity", hcv::kParity, 2, 1},
    // the real kinds: kRealOffset + their index in kRealKinds
    {"rmatrix", hcv::kRealOffset + 0, 2, 1},
    {"rparity", hcv::kRealOffset + 1, 2, 1},
    {"rblocks", hcv::kRealOffset + 2, 3, 2},
    {"phase", hcv::kPhaseKind, 1, 1},
};

PyObject* gate_kinds(PyObject*, PyObject*) {
  PyObject* d = PyDict_New();
  if (!d) return nullptr;
  for (const KindRow& k : kKindTable) {
    PyObject* row = Py_BuildValue("(LLL)", static_cast<long long>(k.code),
                                  static_cast<long long>(k.core_axes),
                                  static_cast<long long>(k.modes));
    if (!row || PyDict_SetItemString(d, k.name, row) < 0) {
      Py_XDECREF(row);
      Py_DECREF(d);
      return nullptr;
    }
    Py_DECREF(row);
  }
  return d;
}

PyMethodDef methods[] = {
    {"gate_kinds", gate_kinds, METH_NOARGS,
     "Gate kind name -> (code, core axes of its array, number of modes) of this build."},
    {"registrations", registrations, METH_NOARGS,
     "FFI target name -> PyCapsule of the handler, for jax.ffi.register_ffi_target."},
    {"build_record", build_record, METH_NOARGS,
     "The build record string (CPU features of the baseline code, code paths, flags)."},
    {"code_paths", code_paths, METH_NOARGS, "The code paths compiled in, lowest first."},
    {"cpu_code_path", cpu_code_path, METH_NOARGS,
     "The best compiled code path this CPU and its OS can run."},
    {"code_path", code_path, METH_NOARGS, "The code path the kernel's calls run now."},
    {"select_code_path", select_code_path, METH_O,
     "Make calls run the named code path (at most cpu_code_path()); returns its name."},
    {nullptr, nullptr, 0, nullptr}};

PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fock_native",
                      "hybridcv's native CPU Fock-state kernel (XLA FFI handlers).", -1, methods};

}  // namespace

PyMODINIT_FUNC PyInit__fock_native(void) { return PyModule_Create(&module); }
