// The x86-64-v3 and x86-64-v4 copies of the per-tile code (tile_ops.h, tile_pass.h), each under
// its `#pragma GCC target`, with the forward and backward tile passes instantiated for the tile
// widths fock_native.cc uses (complex64: 4 and 16 lanes; complex128: 2 and 8). A translation
// unit of their own so that the build compiles them beside fock_native.cc, in parallel
// (setup.py); fock_native.cc picks a copy at run time (its section "instruction sets"). As
// there, the standard library is included before the pragmas, so its templates stay baseline
// code.

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "plan.h"

#if HCV_X86_DISPATCH
#define HCV_INSTANTIATE(T, W)                                                                  \
  template void forward_tile<T, W>(const Plan&, int64_t, const std::complex<T>*,                \
                                   std::complex<T>*);                                          \
  template void backward_tile<T, W>(const Plan&, int64_t, const std::complex<T>*,               \
                                    const std::complex<T>*, std::complex<T>*, double*, int64_t);

#pragma GCC push_options
#pragma GCC target("arch=x86-64-v3")
namespace hcv {
namespace isa_v3 {
#include "tile_ops.h"
#include "tile_pass.h"
HCV_INSTANTIATE(float, 4)
HCV_INSTANTIATE(float, 16)
HCV_INSTANTIATE(double, 2)
HCV_INSTANTIATE(double, 8)
}  // namespace isa_v3
}  // namespace hcv
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("arch=x86-64-v4,prefer-vector-width=512")
namespace hcv {
namespace isa_v4 {
#include "tile_ops.h"
#include "tile_pass.h"
HCV_INSTANTIATE(float, 4)
HCV_INSTANTIATE(float, 16)
HCV_INSTANTIATE(double, 2)
HCV_INSTANTIATE(double, 8)
}  // namespace isa_v4
}  // namespace hcv
#pragma GCC pop_options
#endif
