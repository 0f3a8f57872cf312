// The names of builders, kernel variants and layouts, the layout each device traces, and phase
// sums (bvhforge/bvh.h).
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/error.h"
#include "cpu/simd8.h"

namespace bvhforge {

double total_ms(const std::vector<Phase>& phases) {
    double total = 0;
    for (const Phase& p : phases) total += p.ms;
    return total;
}

const char* builder_name(Builder builder) {
    switch (builder) {
        case Builder::lbvh: return "lbvh";
        case Builder::sah: return "sah";
        case Builder::sweep: return "sweep";
        case Builder::hploc: return "hploc";
    }
    return "?";
}

Builder parse_builder(const std::string& name) {
    if (name == "lbvh") return Builder::lbvh;
    if (name == "sah") return Builder::sah;
    if (name == "sweep") return Builder::sweep;
    if (name == "hploc") return Builder::hploc;
    throw Error("unknown builder '" + name + "' (expected lbvh, hploc, sah or sweep)");
}

const char* hploc_kernel_name(HplocKernel kernel) {
    switch (kernel) {
        case HplocKernel::standard: return "standard";
        case HplocKernel::shared_counter: return "shared-counter";
        case HplocKernel::key64: return "key64";
        case HplocKernel::block256: return "block256";
    }
    return "?";
}

const char* trace_layout_name(TraceLayout layout) {
    switch (layout) {
        case TraceLayout::automatic: return "auto";
        case TraceLayout::bvh2: return "bvh2";
        case TraceLayout::wide8: return "wide8";
        case TraceLayout::simd8: return "simd8";
    }
    return "?";
}

TraceLayout parse_trace_layout(const std::string& name) {
    for (TraceLayout l : {TraceLayout::automatic, TraceLayout::bvh2, TraceLayout::wide8, TraceLayout::simd8}) {
        if (name == trace_layout_name(l)) return l;
    }
    throw Error("unknown trace layout '" + name + "' (expected auto, bvh2, wide8 or simd8)");
}

TraceLayout resolved_trace_layout(const BuildOptions& o, bool gpu, uint32_t largest_leaf) {
    if (o.layout != TraceLayout::automatic) return o.layout;
    (void)largest_leaf;
    if (gpu) return TraceLayout::bvh2;  // wide8 measured 0.72-0.89x of it on an H200 (issue 12)
    return cpu::simd8_available() ? TraceLayout::simd8 : TraceLayout::bvh2;
}

bool simd8_supported() { return cpu::simd8_available(); }

std::string wide8_leaf_message(const std::string& found) {
    return "the wide8 layout takes leaves of at most " + std::to_string(kWide8MaxLeaf) + " triangles; " + found +
           " (use smaller leaves, or the bvh2 layout)";
}

HplocKernel parse_hploc_kernel(const std::string& name) {
    for (HplocKernel k : {HplocKernel::standard, HplocKernel::shared_counter, HplocKernel::key64, HplocKernel::block256}) {
        if (name == hploc_kernel_name(k)) return k;
    }
    throw Error("unknown H-PLOC kernel '" + name + "' (expected standard, shared-counter, key64 or block256)");
}

}  // namespace bvhforge
