// The plan of one kernel call (gate descriptors, the tile geometry) and the build's code paths:
// shared by fock_native.cc (plans, threads, handlers, the baseline copy of the per-tile code)
// and isa_copies.cc (its x86-64-v3 and v4 copies), which are compiled apart so that the build
// compiles them at once (setup.py). Everything here is inline or a type: one definition for
// both translation units.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

// The x86-64-v3/v4 copies of the per-tile code (section "instruction sets"): GCC 12 or newer on
// x86-64; -DHCV_NO_DISPATCH (in HYBRIDCV_NATIVE_FLAGS) builds the baseline copy alone.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12 && \
    !defined(HCV_NO_DISPATCH)
#define HCV_X86_DISPATCH 1
#else
#define HCV_X86_DISPATCH 0
#endif
#if HCV_X86_DISPATCH
#define HCV_CODE_PATHS "baseline x86-64-v3 x86-64-v4"
#else
#define HCV_CODE_PATHS "baseline"
#endif

#include "block.h"
#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace hcv {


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

inline int64_t ipow(int64_t b, int64_t e) {
  int64_t r = 1;
  while (e-- > 0) r *= b;
  return r;
}

inline int64_t core_size(int64_t kind, int64_t D) {
  return kind == kMatrix || kind == kParity ? D * D : kind == kDiag ? D : (2 * D - 1) * D * D;
}

inline ffi::Error invalid(const std::string& msg) {
  return ffi::Error(ffi::ErrorCode::kInvalidArgument, "hybridcv native kernel: " + msg);
}

// Rows whose digits on the given modes are zero: the bases of a gate on those modes.
inline std::vector<int64_t> rest_rows(int64_t M, int64_t D, int64_t a, int64_t b) {
  std::vector<int64_t> out;
  const int64_t dim = ipow(D, M), sa = ipow(D, M - 1 - a), sb = b < 0 ? 1 : ipow(D, M - 1 - b);
  for (int64_t r = 0; r < dim; ++r)
    if ((r / sa) % D == 0 && (b < 0 || (r / sb) % D == 0)) out.push_back(r);
  return out;
}

inline const std::vector<int64_t>* keep(Plan& P, std::vector<int64_t> v) {
  P.store->ints.push_back(std::make_unique<std::vector<int64_t>>(std::move(v)));
  return P.store->ints.back().get();
}

// The blocks of a dense gate (tile_ops.h): one D x D block for a single-mode matrix, one block
// per total photon number N for a two-mode gate (rows (m, N-m) with both inside the cutoff).
inline void dense_blocks(Plan& P, GateDesc& d, std::map<std::pair<int64_t, int64_t>,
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

inline ffi::Error make_plan(Plan& P, ffi::DataType dt, const ffi::AnyBuffer& ket, int64_t n_modes,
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
inline ffi::Error cached_plan(Plan& P, ffi::DataType dt, const ffi::AnyBuffer& ket, int64_t n_modes,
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

inline ffi::Error check_gate_buffer(const Plan& P, size_t g, const ffi::AnyBuffer& buf,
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

struct TileRange {
  int64_t group, first, count;  // group o, first sample index (global), valid lanes
};

inline TileRange tile_range(const Plan& P, int64_t t) {
  const int64_t o = t / P.tpg, j = t % P.tpg;
  return {o, o * P.B + j * P.W, std::min<int64_t>(P.W, P.B - j * P.W)};
}


}  // namespace hcv
