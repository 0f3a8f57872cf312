// build_bvh_cpu: validation, then the chosen builder.
#include "bvhforge/bvh.h"
#include "bvhforge/error.h"
#include "cpu/builders_cpu.h"

namespace bvhforge {

double Bvh::build_ms() const {
    double total = 0;
    for (const Phase& p : phases) total += p.ms;
    return total;
}

Bvh build_bvh_cpu(const Mesh& mesh, const BuildOptions& options) {
    validate_mesh(mesh);
    Bvh bvh;
    bvh.options = options;
    switch (options.builder) {
        case Builder::lbvh: cpu::build_lbvh(mesh, options, bvh); break;
        case Builder::sah: cpu::build_sah(mesh, options, bvh); break;
        default: throw Error("unknown builder");
    }
    return bvh;
}

const char* builder_name(Builder builder) {
    switch (builder) {
        case Builder::lbvh: return "lbvh";
        case Builder::sah: return "sah";
    }
    return "?";
}

Builder parse_builder(const std::string& name) {
    if (name == "lbvh") return Builder::lbvh;
    if (name == "sah") return Builder::sah;
    throw Error("unknown builder '" + name + "' (expected lbvh or sah)");
}

}  // namespace bvhforge
