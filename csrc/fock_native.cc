// hybridcv native CPU kernel: a whole sequence of Fock-basis gates applied to a batch of kets in
// one XLA FFI call, and its backward pass (docs/kernel.md).
//
// Handlers (registered from Python by hybridcv.fock.native):
//   hybridcv_fock_apply(ket, *gates) -> ket'
//   hybridcv_fock_apply_vjp(ket, ket'_bar, *gates) -> (ket_bar, *gate_bars)
// Attributes: n_modes, cutoff, batch (the innermost batch B of the ket), threads (0 = all
// hardware threads), tape_mb (per-thread memory for the backward tape), and one entry per gate
// in the int64 arrays kinds (0 matrix (D,D), 1 diagonal (D,), 2 photon-number blocks
// (2D-1,D,D), 3 a (D,D) matrix that couples only photon numbers of equal parity), mode_a, mode_b (-1 for one-mode gates), per_sample (0/1).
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
#include <vector>

#include "tile_ops.h"
#include "worker_pool.h"
#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace hcv {
namespace {

// Gate kinds of the `kinds` attribute: complex arrays 0-3, and their real-coefficient forms 4-6
// (a real D x D matrix, a real parity matrix, real photon-number blocks), whose arrays are real.
enum Kind : int64_t { kMatrix = 0, kDiag = 1, kBlocks = 2, kParity = 3 };
constexpr int64_t kRealOffset = 4;  // kinds 4, 5, 6 = real matrix, real parity, real blocks
constexpr int64_t kRealKinds[] = {kMatrix, kParity, kBlocks};
// Kind 7: a phase gate, diag(e^{i theta_n}) given by its real angles theta (D,); the kernel forms
// the phases per tile and returns the angles' cotangent theta_bar = -Im(d d_bar).
constexpr int64_t kPhaseKind = 7;

struct GateDesc {
  int64_t kind = 0, a = 0, b = -1;  // kind: kMatrix, kDiag, kBlocks or kParity
  bool ps = false;
  bool real = false;          // real arrays (kinds 4-7)
  bool phase = false;         // kind 7: real angles of a diagonal phase gate
  int64_t ph_off = 0;         // offset (reals) of its phases in a tile's phase buffer
  int64_t core = 0;           // complex elements per copy
  const void* data = nullptr; // input array
  void* ct = nullptr;         // cotangent output (backward only)
  int64_t ps_off = 0;         // offset (reals) of this gate's lanes in a tile's coefficient buffer
  int64_t part_off = 0;       // offset (doubles) of this gate's shared cotangent partials
  int64_t sa = 0;             // row stride of the first mode (diagonals)
  const std::vector<int64_t>* bases = nullptr;  // dense gates: base rows (tile_ops.h, Block)
  const Block* blocks = nullptr;                // dense gates: their blocks
  int64_t nblocks = 0;
};

// Bases, offsets and blocks of a plan; shared by the copies of a cached plan.
struct PlanStore {
  std::vector<std::unique_ptr<std::vector<int64_t>>> ints;
  std::vector<std::unique_ptr<std::vector<Block>>> blocks;
};

struct Plan {
  int64_t M = 0, D = 0, B = 0, dim = 0, N = 0, O = 0;
  int64_t tpg = 0, ntiles = 0;
  int W = 0;
  std::vector<GateDesc> gates;
  std::shared_ptr<PlanStore> store = std::make_shared<PlanStore>();
  int64_t ps_size = 0;    // reals per tile for all per-sample gate coefficients
  int64_t ph_size = 0;    // reals per tile for the phases of all phase gates
  int64_t part_size = 0;  // doubles per thread slot for shared cotangents
  int64_t acc_size = 0;   // reals: the largest gate cotangent accumulator (core * 2W)
  double work = 0;        // rough flop count of one forward pass, for the threading decision
};

int64_t ipow(int64_t b, int64_t e) {
  int64_t r = 1;
  while (e-- > 0) r *= b;
  return r;
}

int64_t core_size(int64_t kind, int64_t D) {
  return kind == kMatrix || kind == kParity ? D * D : kind == kDiag ? D : (2 * D - 1) * D * D;
}

ffi::Error invalid(const std::string& msg) {
  return ffi::Error(ffi::ErrorCode::kInvalidArgument, "hybridcv native kernel: " + msg);
}

// Rows whose digits on the given modes are zero: the bases of a gate on those modes.
std::vector<int64_t> rest_rows(int64_t M, int64_t D, int64_t a, int64_t b) {
  std::vector<int64_t> out;
  const int64_t dim = ipow(D, M), sa = ipow(D, M - 1 - a), sb = b < 0 ? 1 : ipow(D, M - 1 - b);
  for (int64_t r = 0; r < dim; ++r)
    if ((r / sa) % D == 0 && (b < 0 || (r / sb) % D == 0)) out.push_back(r);
  return out;
}

const std::vector<int64_t>* keep(Plan& P, std::vector<int64_t> v) {
  P.store->ints.push_back(std::make_unique<std::vector<int64_t>>(std::move(v)));
  return P.store->ints.back().get();
}

// The blocks of a dense gate (tile_ops.h): one D x D block for a single-mode matrix, one block
// per total photon number N for a two-mode gate (rows (m, N-m) with both inside the cutoff).
void dense_blocks(Plan& P, GateDesc& d, std::map<std::pair<int64_t, int64_t>,
                                                const std::vector<int64_t>*>& bases) {
  const int64_t D = P.D;
  auto key = std::make_pair(std::min(d.a, d.kind == kBlocks ? d.b : d.a),
                            std::max(d.a, d.kind == kBlocks ? d.b : d.a));
  if (d.kind != kBlocks) key.second = -1;
  auto it = bases.find(key);
  if (it == bases.end())
    it = bases.emplace(key, keep(P, rest_rows(P.M, D, key.first, key.second))).first;
  d.bases = it->second;
  auto blocks = std::make_unique<std::vector<Block>>();
  if (d.kind == kMatrix) {
    std::vector<int64_t> off(D);
    for (int64_t i = 0; i < D; ++i) off[i] = i * d.sa;
    blocks->push_back(Block{D, 0, D, 1, keep(P, std::move(off))->data()});
  } else if (d.kind == kParity) {  // even rows with even columns, odd with odd
    for (int64_t par = 0; par < 2 && par < D; ++par) {
      std::vector<int64_t> off;
      for (int64_t i = par; i < D; i += 2) off.push_back(i * d.sa);
      const auto cnt = static_cast<int64_t>(off.size());
      blocks->push_back(Block{cnt, par * D + par, 2 * D, 2, keep(P, std::move(off))->data()});
    }
  } else {
    const int64_t sb = ipow(D, P.M - 1 - d.b);
    for (int64_t N = 0; N <= 2 * D - 2; ++N) {
      const int64_t lo = std::max<int64_t>(0, N - D + 1), hi = std::min<int64_t>(N, D - 1);
      std::vector<int64_t> off;
      for (int64_t m = lo; m <= hi; ++m) off.push_back(m * d.sa + (N - m) * sb);
      blocks->push_back(
          Block{hi - lo + 1, (N * D + lo) * D + lo, D, 1, keep(P, std::move(off))->data()});
    }
  }
  d.blocks = blocks->data();
  d.nblocks = static_cast<int64_t>(blocks->size());
  P.store->blocks.push_back(std::move(blocks));
}

ffi::Error make_plan(Plan& P, ffi::DataType dt, const ffi::AnyBuffer& ket, int64_t n_modes,
                     int64_t cutoff, int64_t batch, ffi::Span<const int64_t> kinds,
                     ffi::Span<const int64_t> mode_a, ffi::Span<const int64_t> mode_b,
                     ffi::Span<const int64_t> per_sample, size_t n_arrays, int small_w,
                     int big_w) {
  P.M = n_modes;
  P.D = cutoff;
  P.B = batch;
  if (P.M < 1 || P.D < 1 || P.B < 1) return invalid("n_modes, cutoff and batch must be >= 1");
  const size_t G = kinds.size();
  if (mode_a.size() != G || mode_b.size() != G || per_sample.size() != G || n_arrays != G)
    return invalid("gate attribute arrays and gate buffers differ in length");
  auto dims = ket.dimensions();
  if (static_cast<int64_t>(dims.size()) < P.M + 1) return invalid("ket rank too small");
  for (int64_t k = 0; k < P.M; ++k)
    if (dims[dims.size() - 1 - k] != P.D) return invalid("ket mode axes must equal the cutoff");
  if (dims[dims.size() - 1 - P.M] != P.B) return invalid("ket batch axis differs from `batch`");
  P.dim = ipow(P.D, P.M);
  P.N = static_cast<int64_t>(ket.element_count()) / P.dim;
  P.O = P.N / P.B;
  P.W = P.B <= small_w ? small_w : big_w;
  P.tpg = (P.B + P.W - 1) / P.W;
  P.ntiles = P.O * P.tpg;
  std::map<std::pair<int64_t, int64_t>, const std::vector<int64_t>*> bases;
  P.gates.resize(G);
  for (size_t g = 0; g < G; ++g) {
    GateDesc& d = P.gates[g];
    if (kinds[g] < 0 || kinds[g] > kPhaseKind)
      return invalid("unknown gate kind " + std::to_string(kinds[g]));
    d.real = kinds[g] >= kRealOffset;
    d.phase = kinds[g] == kPhaseKind;
    d.kind = d.phase ? kDiag : d.real ? kRealKinds[kinds[g] - kRealOffset] : kinds[g];
    d.a = mode_a[g];
    d.b = mode_b[g];
    d.ps = per_sample[g] != 0;
    if (d.a < 0 || d.a >= P.M) return invalid("gate mode out of range");
    if (d.kind == kBlocks && (d.b < 0 || d.b >= P.M || d.b == d.a))
      return invalid("a two-mode gate needs two distinct modes");
    d.core = core_size(d.kind, P.D);
    d.sa = ipow(P.D, P.M - 1 - d.a);
    if (d.kind != kDiag) dense_blocks(P, d, bases);
    if (d.phase) {
      d.ph_off = P.ph_size;
      P.ph_size += d.core * 2 * (d.ps ? P.W : 1);
    }
    if (d.ps && !d.phase) {
      d.ps_off = P.ps_size;
      P.ps_size += d.core * (d.real ? 1 : 2) * P.W;
    }
    if (!d.ps) {
      d.part_off = P.part_size;
      P.part_size += d.core * 2 * P.O;
    }
    P.acc_size = std::max(P.acc_size, d.core * 2 * P.W);
    P.work += (d.kind == kDiag ? 6.0 : (d.real ? 4.0 : 8.0) * P.D) * P.dim;
  }
  for (GateDesc& d : P.gates)  // phases live after the per-sample coefficients
    if (d.phase) d.ph_off += P.ps_size;
  P.work *= static_cast<double>(P.N);
  (void)dt;
  return ffi::Error::Success();
}

// Plans depend only on the attributes and the ket's shape: cache them (a training loop calls the
// same two programs thousands of times). The cache is bounded; a copy shares the store.
ffi::Error cached_plan(Plan& P, ffi::DataType dt, const ffi::AnyBuffer& ket, int64_t n_modes,
                       int64_t cutoff, int64_t batch, ffi::Span<const int64_t> kinds,
                       ffi::Span<const int64_t> mode_a, ffi::Span<const int64_t> mode_b,
                       ffi::Span<const int64_t> per_sample, size_t n_arrays, int small_w,
                       int big_w) {
  static std::mutex mu;
  static std::map<std::vector<int64_t>, Plan> cache;
  std::vector<int64_t> key = {static_cast<int64_t>(dt), n_modes, cutoff, batch,
                              static_cast<int64_t>(ket.element_count()),
                              static_cast<int64_t>(n_arrays), small_w, big_w};
  for (auto span : {kinds, mode_a, mode_b, per_sample}) {
    key.push_back(static_cast<int64_t>(span.size()));
    key.insert(key.end(), span.begin(), span.end());
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    auto it = cache.find(key);
    if (it != cache.end()) {
      P = it->second;
      return ffi::Error::Success();
    }
  }
  if (auto e = make_plan(P, dt, ket, n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample,
                         n_arrays, small_w, big_w);
      e.failure())
    return e;
  std::lock_guard<std::mutex> lock(mu);
  if (cache.size() >= 256) cache.clear();
  cache.emplace(std::move(key), P);
  return ffi::Error::Success();
}

ffi::Error check_gate_buffer(const Plan& P, size_t g, const ffi::AnyBuffer& buf,
                             ffi::DataType dt) {
  const GateDesc& d = P.gates[g];
  const ffi::DataType want = d.real ? ffi::ToReal(dt) : dt;
  if (buf.element_type() != want)
    return invalid("gate " + std::to_string(g) + (d.real ? " must be real with the ket's precision"
                                                          : " dtype differs from the ket's"));
  const int64_t copies = static_cast<int64_t>(buf.element_count()) / d.core;
  if (copies * d.core != static_cast<int64_t>(buf.element_count()) ||
      copies != (d.ps ? P.N : P.O))
    return invalid("gate " + std::to_string(g) + " has " + std::to_string(buf.element_count()) +
                   " elements; expected " + std::to_string(d.ps ? P.N : P.O) + " copies of " +
                   std::to_string(d.core));
  return ffi::Error::Success();
}

// ---- per-thread scratch ---------------------------------------------------------------------
template <typename T>
struct Scratch {
  std::vector<T> state, chi, tmp, ps, ph, acc, tape, ckpt;
  static void fit(std::vector<T>& v, size_t n) {
    if (v.size() < n) v.resize(n);
  }
};

template <typename T, int W>
Scratch<T>& scratch() {
  static thread_local Scratch<T> s;
  return s;
}

// ---- tiles ------------------------------------------------------------------------------------
struct TileRange {
  int64_t group, first, count;  // group o, first sample index (global), valid lanes
};

inline TileRange tile_range(const Plan& P, int64_t t) {
  const int64_t o = t / P.tpg, j = t % P.tpg;
  return {o, o * P.B + j * P.W, std::min<int64_t>(P.W, P.B - j * P.W)};
}

// Layout changes between XLA's (sample, row) complex arrays and a tile, blocked over 16 rows so
// that the tile's cache lines stay in L1 while all W samples visit them.
constexpr int64_t kRowBlock = 16;

template <typename T, int W>
void load_tile(const Plan& P, const std::complex<T>* src, const TileRange& tr, T* st) {
  if (tr.count < W) std::memset(st, 0, sizeof(T) * P.dim * 2 * W);
  for (int64_t r0 = 0; r0 < P.dim; r0 += kRowBlock) {
    const int64_t r1 = std::min(P.dim, r0 + kRowBlock);
    for (int64_t w = 0; w < tr.count; ++w) {
      const T* s = reinterpret_cast<const T*>(src + (tr.first + w) * P.dim);
      for (int64_t r = r0; r < r1; ++r) {
        st[r * 2 * W + w] = s[2 * r];
        st[r * 2 * W + W + w] = s[2 * r + 1];
      }
    }
  }
}

template <typename T, int W>
void store_tile(const Plan& P, std::complex<T>* dst, const TileRange& tr, const T* st) {
  for (int64_t r0 = 0; r0 < P.dim; r0 += kRowBlock) {
    const int64_t r1 = std::min(P.dim, r0 + kRowBlock);
    for (int64_t w = 0; w < tr.count; ++w) {
      T* d = reinterpret_cast<T*>(dst + (tr.first + w) * P.dim);
      for (int64_t r = r0; r < r1; ++r) {
        d[2 * r] = st[r * 2 * W + w];
        d[2 * r + 1] = st[r * 2 * W + W + w];
      }
    }
  }
}

// Per-sample coefficients of every per-sample gate for the tile's lanes (zero in padded lanes).
template <typename T, int W>
void gather_ps(const Plan& P, const TileRange& tr, T* ps) {
  for (const GateDesc& d : P.gates) {
    if (!d.ps || d.phase) continue;  // phases: gather_phases
    T* out = ps + d.ps_off;
    if (d.real) {  // W lanes per element
      std::memset(out, 0, sizeof(T) * d.core * W);
      const auto* src = static_cast<const T*>(d.data);
      for (int64_t w = 0; w < tr.count; ++w)
        for (int64_t e = 0; e < d.core; ++e) out[e * W + w] = src[(tr.first + w) * d.core + e];
      continue;
    }
    std::memset(out, 0, sizeof(T) * d.core * 2 * W);
    const auto* src = static_cast<const std::complex<T>*>(d.data);
    for (int64_t w = 0; w < tr.count; ++w) {
      const std::complex<T>* s = src + (tr.first + w) * d.core;
      for (int64_t e = 0; e < d.core; ++e) {
        out[e * 2 * W + w] = s[e].real();
        out[e * 2 * W + W + w] = s[e].imag();
      }
    }
  }
}

// The phases e^{i theta} of every phase gate for the tile: one complex number per element for a
// shared gate (its group's angles), 2W lanes per element for a per-sample gate. Written after
// the per-sample coefficients, in the same buffer (offset P.ps_size).
template <typename T, int W>
void gather_phases(const Plan& P, const TileRange& tr, T* ph) {
  for (const GateDesc& d : P.gates) {
    if (!d.phase) continue;
    T* out = ph + d.ph_off;
    const auto* src = static_cast<const T*>(d.data);
    if (!d.ps) {
      for (int64_t e = 0; e < d.core; ++e) {
        const T t = src[tr.group * d.core + e];
        out[2 * e] = std::cos(t);
        out[2 * e + 1] = std::sin(t);
      }
      continue;
    }
    std::memset(out, 0, sizeof(T) * d.core * 2 * W);
    for (int64_t w = 0; w < tr.count; ++w)
      for (int64_t e = 0; e < d.core; ++e) {
        const T t = src[(tr.first + w) * d.core + e];
        out[e * 2 * W + w] = std::cos(t);
        out[e * 2 * W + W + w] = std::sin(t);
      }
  }
}

// The tile's coefficients of gate d (ps: the tile's coefficient buffer, phases after P.ps_size).
template <typename T, int W>
inline const T* gate_coef(const GateDesc& d, const TileRange& tr, const T* ps) {
  if (d.phase) return ps + d.ph_off;
  if (d.ps) return ps + d.ps_off;
  if (d.real) return static_cast<const T*>(d.data) + tr.group * d.core;
  return reinterpret_cast<const T*>(static_cast<const std::complex<T>*>(d.data) +
                                    tr.group * d.core);
}

// dst = G src for one gate (dst may equal src).
template <typename T, int W>
void apply_gate(const Plan& P, const GateDesc& d, const TileRange& tr, const T* ps, T* dst,
                const T* src, T* tmp) {
  const T* coef = gate_coef<T, W>(d, tr, ps);
  const auto nb = static_cast<int64_t>(d.nblocks);
  const auto nbases = static_cast<int64_t>(d.bases ? d.bases->size() : 0);
  if (d.kind == kDiag) {
    if (d.ps) apply_diag<T, W, true>(dst, src, coef, P.D, d.sa, P.dim);
    else apply_diag<T, W, false>(dst, src, coef, P.D, d.sa, P.dim);
  } else if (d.real) {
    if (d.ps)
      apply_dense<T, W, true, false, true>(dst, src, coef, d.blocks, nb, d.bases->data(), nbases,
                                           tmp);
    else
      apply_dense<T, W, false, false, true>(dst, src, coef, d.blocks, nb, d.bases->data(),
                                            nbases, tmp);
  } else if (d.ps) {
    apply_dense<T, W, true, false>(dst, src, coef, d.blocks, nb, d.bases->data(), nbases, tmp);
  } else {
    apply_dense<T, W, false, false>(dst, src, coef, d.blocks, nb, d.bases->data(), nbases, tmp);
  }
}

template <typename T, int W>
void forward_tile(const Plan& P, int64_t t, const std::complex<T>* ket, std::complex<T>* out) {
  Scratch<T>& s = scratch<T, W>();
  const int64_t row = 2 * W;
  Scratch<T>::fit(s.state, P.dim * row);
  Scratch<T>::fit(s.tmp, 8 * P.D * row);
  Scratch<T>::fit(s.ps, std::max<int64_t>(P.ps_size + P.ph_size, 1));
  const TileRange tr = tile_range(P, t);
  load_tile<T, W>(P, ket, tr, s.state.data());
  gather_ps<T, W>(P, tr, s.ps.data());
  gather_phases<T, W>(P, tr, s.ps.data());
  for (const GateDesc& d : P.gates)
    apply_gate<T, W>(P, d, tr, s.ps.data(), s.state.data(), s.state.data(), s.tmp.data());
  store_tile<T, W>(P, out, tr, s.state.data());
}

// Backward step of gate d: its cotangent from the tile's chi (the cotangent of its output) and
// its input x, reduced into the thread's partials (shared gates) or written per sample; then
// chi <- G^T chi.
template <typename T, int W>
void vjp_gate(const Plan& P, const GateDesc& d, const TileRange& tr, const T* ps, T* chi,
              const T* x, T* tmp, T* acc, double* part) {
  std::memset(acc, 0, sizeof(T) * d.core * 2 * W);
  const T* coef = gate_coef<T, W>(d, tr, ps);
  if (d.kind == kDiag) {
    if (d.ps) vjp_diag<T, W, true>(chi, x, coef, P.D, d.sa, P.dim, acc);
    else vjp_diag<T, W, false>(chi, x, coef, P.D, d.sa, P.dim, acc);
  } else {
    const auto nb = static_cast<int64_t>(d.nblocks);
    const auto nbases = static_cast<int64_t>(d.bases->size());
    const int64_t* bs = d.bases->data();
    if (d.real && d.ps) vjp_dense<T, W, true, true>(chi, x, coef, d.blocks, nb, bs, nbases, tmp, acc);
    else if (d.real) vjp_dense<T, W, false, true>(chi, x, coef, d.blocks, nb, bs, nbases, tmp, acc);
    else if (d.ps) vjp_dense<T, W, true>(chi, x, coef, d.blocks, nb, bs, nbases, tmp, acc);
    else vjp_dense<T, W, false>(chi, x, coef, d.blocks, nb, bs, nbases, tmp, acc);
  }
  if (d.phase) {  // theta_bar = -Im(d d_bar), d = e^{i theta}
    auto* ct = static_cast<T*>(d.ct);
    for (int64_t e = 0; e < d.core; ++e) {
      if (d.ps) {
        for (int64_t w = 0; w < tr.count; ++w) {
          const T cr = coef[e * 2 * W + w], ci = coef[e * 2 * W + W + w];
          ct[(tr.first + w) * d.core + e] = -(cr * acc[e * 2 * W + W + w] + ci * acc[e * 2 * W + w]);
        }
      } else {
        double sr = 0, si = 0;
        for (int w = 0; w < W; ++w) {
          sr += acc[e * 2 * W + w];
          si += acc[e * 2 * W + W + w];
        }
        part[d.part_off + tr.group * d.core * 2 + 2 * e] -= coef[2 * e] * si + coef[2 * e + 1] * sr;
      }
    }
  } else if (d.ps && d.real) {
    auto* ct = static_cast<T*>(d.ct);
    for (int64_t w = 0; w < tr.count; ++w)
      for (int64_t e = 0; e < d.core; ++e) ct[(tr.first + w) * d.core + e] = acc[e * 2 * W + w];
  } else if (d.ps) {
    auto* ct = static_cast<std::complex<T>*>(d.ct);
    for (int64_t w = 0; w < tr.count; ++w) {
      std::complex<T>* o = ct + (tr.first + w) * d.core;
      for (int64_t e = 0; e < d.core; ++e) o[e] = {acc[e * 2 * W + w], acc[e * 2 * W + W + w]};
    }
  } else {
    double* o = part + d.part_off + tr.group * d.core * 2;
    for (int64_t e = 0; e < d.core; ++e) {
      double re = 0, im = 0;
      for (int w = 0; w < W; ++w) {  // padded lanes hold zeros
        re += acc[e * 2 * W + w];
        im += acc[e * 2 * W + W + w];
      }
      o[2 * e] += re;
      o[2 * e + 1] += im;
    }
  }
}

template <typename T, int W>
void backward_tile(const Plan& P, int64_t t, const std::complex<T>* ket,
                   const std::complex<T>* ct_out, std::complex<T>* ct_ket, double* part,
                   int64_t seg) {
  Scratch<T>& s = scratch<T, W>();
  const int64_t row = 2 * W, tile = P.dim * row;
  const int64_t G = static_cast<int64_t>(P.gates.size());
  const int64_t nseg = G == 0 ? 0 : (G + seg - 1) / seg;
  Scratch<T>::fit(s.state, tile);
  Scratch<T>::fit(s.chi, tile);
  Scratch<T>::fit(s.tmp, 8 * P.D * row);
  Scratch<T>::fit(s.ps, std::max<int64_t>(P.ps_size + P.ph_size, 1));
  Scratch<T>::fit(s.acc, std::max<int64_t>(P.acc_size, 1));
  Scratch<T>::fit(s.tape, std::max<int64_t>(seg, 1) * tile);
  Scratch<T>::fit(s.ckpt, std::max<int64_t>(nseg, 1) * tile);
  const TileRange tr = tile_range(P, t);
  T* ckpt = s.ckpt.data();
  T* tape = s.tape.data();
  load_tile<T, W>(P, ket, tr, ckpt);
  load_tile<T, W>(P, ct_out, tr, s.chi.data());
  gather_ps<T, W>(P, tr, s.ps.data());
  gather_phases<T, W>(P, tr, s.ps.data());
  // checkpoints: the state before gate j * seg, for every segment j
  for (int64_t j = 1; j < nseg; ++j) {
    T* prev = ckpt + (j - 1) * tile;
    T* next = ckpt + j * tile;
    for (int64_t g = (j - 1) * seg; g < j * seg; ++g) {
      apply_gate<T, W>(P, P.gates[g], tr, s.ps.data(), next, prev, s.tmp.data());
      prev = next;
    }
  }
  for (int64_t j = nseg - 1; j >= 0; --j) {
    const int64_t g0 = j * seg, g1 = std::min(G, g0 + seg);
    const T* input = ckpt + j * tile;  // tape[i]: the input of gate g0 + i (tape[0] = checkpoint)
    for (int64_t g = g0; g + 1 < g1; ++g) {
      T* next = tape + (g - g0 + 1) * tile;
      apply_gate<T, W>(P, P.gates[g], tr, s.ps.data(), next, input, s.tmp.data());
      input = next;
    }
    for (int64_t g = g1 - 1; g >= g0; --g) {
      const T* x = g == g0 ? ckpt + j * tile : tape + (g - g0) * tile;
      vjp_gate<T, W>(P, P.gates[g], tr, s.ps.data(), s.chi.data(), x, s.tmp.data(),
                     s.acc.data(), part);
    }
  }
  store_tile<T, W>(P, ct_ket, tr, s.chi.data());
}

// ---- threads ------------------------------------------------------------------------------------
// Tiles are independent, so each thread of the worker pool (worker_pool.h) takes one contiguous
// range of tiles and the threads never meet between gates.

// Threads for this call: `threads` (0 = all hardware threads), at most one per tile, one when
// the call is too small to be worth waking a thread (a few microseconds of work).
int plan_threads(const Plan& P, int threads) {
  const int64_t hw = std::max<int64_t>(std::thread::hardware_concurrency(), 1);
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
  if (P.W == SW)
    run_tiles(P, nthreads, [&](int64_t t, int) { forward_tile<T, SW>(P, t, in, o); });
  else
    run_tiles(P, nthreads, [&](int64_t t, int) { forward_tile<T, BW>(P, t, in, o); });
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
  auto body = [&](int64_t t, int slot) {  // one partial-sum slot per thread range
    double* my = part.data() + stride * slot;
    if (P.W == SW) backward_tile<T, SW>(P, t, in, cto, cti, my, seg);
    else backward_tile<T, BW>(P, t, in, cto, cti, my, seg);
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

PyMethodDef methods[] = {
    {"registrations", registrations, METH_NOARGS,
     "FFI target name -> PyCapsule of the handler, for jax.ffi.register_ffi_target."},
    {nullptr, nullptr, 0, nullptr}};

PyModuleDef module = {PyModuleDef_HEAD_INIT, "_fock_native",
                      "hybridcv's native CPU Fock-state kernel (XLA FFI handlers).", -1, methods};

}  // namespace

PyMODINIT_FUNC PyInit__fock_native(void) { return PyModule_Create(&module); }
