// build_bvh_cpu: validation, then the chosen builder.
#include "bvhforge/bvh.h"
#include "bvhforge/error.h"
#include "core/trace_layout.h"
#include "cpu/builders_cpu.h"
#include "cpu/parallel.h"

namespace bvhforge {

double Bvh::build_ms() const { return total_ms(phases); }

namespace cpu {

void build_trace_layout(Bvh& bvh) {
    bvh.trace.assign(bvh.nodes.size(), TraceNode{});
    if (bvh.nodes.size() == 1) {
        bvh.trace[0] = core::make_single_leaf_trace(bvh.nodes[0]);
        return;
    }
    const int64_t count = static_cast<int64_t>(bvh.nodes.size());
#pragma omp parallel for schedule(static) if (count > kMinParallelWork)
    for (int64_t k = 0; k < count; ++k) {
        const BvhNode& n = bvh.nodes[k];
        if (n.is_leaf()) continue;
        bvh.trace[k] = core::make_trace_node(bvh.nodes[n.left()], n.left(), bvh.nodes[n.right()], n.right());
    }
}

}  // namespace cpu

Bvh build_bvh_cpu(const Mesh& mesh, const BuildOptions& options) {
    validate_mesh(mesh);
    return cpu::build_tree(mesh, options);
}

Bvh cpu::build_tree(const Mesh& mesh, const BuildOptions& options) {
    Bvh bvh;
    bvh.options = options;
    switch (options.builder) {
        case Builder::lbvh: cpu::build_lbvh(mesh, options, bvh); break;
        case Builder::sah: cpu::build_sah(mesh, options, bvh); break;
        case Builder::hploc: cpu::build_hploc(mesh, options, bvh); break;
        default: throw Error("unknown builder");
    }
    return bvh;
}

}  // namespace bvhforge
