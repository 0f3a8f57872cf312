// Wide-BVH conversion and SAH-driven leaf collapsing on the CPU, with their statistics and
// validator.
#include <algorithm>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/wide.h"
#include "core/math/vec.h"
#include "core/wide.h"
#include "cpu/builders_cpu.h"
#include "util/timer.h"

namespace bvhforge {

WideBvh convert_to_wide(const Bvh& bvh, uint32_t width) {
    if (width != 4 && width != 8) throw Error("convert_to_wide: width must be 4 or 8, got " + std::to_string(width));
    if (bvh.nodes.empty()) throw Error("convert_to_wide: empty BVH");
    WideBvh out;
    out.width = width;
    out.prim_ids = bvh.prim_ids;
    out.triangles = bvh.triangles;
    PhaseTimer timer(out.phases);
    // Breadth-first: wide node k is made from BVH2 node source[k].
    std::vector<uint32_t> source{0};
    uint32_t chosen[WideNode::kMaxWidth];
    for (size_t k = 0; k < source.size(); ++k) {
        const uint32_t count = core::wide_node_children(bvh.nodes.data(), source[k], width, chosen);
        out.nodes.push_back(core::make_wide_node(bvh.nodes.data(), chosen, count, static_cast<uint32_t>(source.size())));
        for (uint32_t j = 0; j < count; ++j) {
            if (!bvh.nodes[chosen[j]].is_leaf()) source.push_back(chosen[j]);
        }
    }
    timer.end("convert");
    return out;
}

namespace {

struct CollapsePlan {
    std::vector<uint32_t> count;    // triangles under each node
    std::vector<uint8_t> collapse;  // this node becomes a leaf
};

/// Post-order DP over the tree (explicit stack): each node's triangle count, cost and choice.
CollapsePlan plan_collapse(const Bvh& bvh, uint32_t max_leaf) {
    const size_t n = bvh.nodes.size();
    CollapsePlan plan{std::vector<uint32_t>(n, 0), std::vector<uint8_t>(n, 0)};
    std::vector<double> cost(n, 0.0);
    std::vector<std::pair<uint32_t, bool>> stack{{0, false}};
    while (!stack.empty()) {
        const auto [id, children_done] = stack.back();
        stack.pop_back();
        const BvhNode& node = bvh.nodes[id];
        const double area = core::surface_area(node.bounds);
        if (node.is_leaf()) {
            plan.count[id] = node.leaf_count();
            cost[id] = core::leaf_cost(area, node.leaf_count());
            plan.collapse[id] = 1;
            continue;
        }
        if (!children_done) {
            stack.push_back({id, true});
            stack.push_back({node.right(), false});
            stack.push_back({node.left(), false});
            continue;
        }
        const uint32_t count = plan.count[node.left()] + plan.count[node.right()];
        const double as_inner = core::inner_cost(area, cost[node.left()] + cost[node.right()]);
        const double as_leaf = core::leaf_cost(area, count);
        plan.count[id] = count;
        plan.collapse[id] = count <= max_leaf && as_leaf <= as_inner;
        cost[id] = plan.collapse[id] ? as_leaf : as_inner;
    }
    return plan;
}

/// Appends the slots of every leaf under `id`, left to right.
void gather_slots(const Bvh& bvh, uint32_t id, std::vector<uint32_t>& slots) {
    std::vector<uint32_t> stack{id};
    while (!stack.empty()) {
        const BvhNode& node = bvh.nodes[stack.back()];
        stack.pop_back();
        if (node.is_leaf()) {
            for (uint32_t s = node.first_slot(); s < node.first_slot() + node.leaf_count(); ++s) slots.push_back(s);
        } else {
            stack.push_back(node.right());
            stack.push_back(node.left());
        }
    }
}

}  // namespace

Bvh collapse_leaves(const Bvh& bvh, uint32_t max_leaf_size) {
    if (max_leaf_size < 1) throw Error("collapse_leaves: max_leaf_size must be at least 1");
    if (bvh.nodes.empty()) throw Error("collapse_leaves: empty BVH");
    Bvh out;
    out.options = bvh.options;
    PhaseTimer timer(out.phases);
    const CollapsePlan plan = plan_collapse(bvh, max_leaf_size);
    // Pre-order rebuild: a kept inner node at position p has its left child at p + 1.
    struct Item {
        uint32_t source, parent, depth;
        bool is_right;
    };
    std::vector<Item> stack{{0, 0xFFFFFFFFu, 0, false}};
    std::vector<uint32_t> slots;
    uint32_t depth = 0;
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const uint32_t here = static_cast<uint32_t>(out.nodes.size());
        if (it.parent != 0xFFFFFFFFu) {
            if (it.is_right) out.nodes[it.parent].b = here;
            else out.nodes[it.parent].a = here;
        }
        const BvhNode& node = bvh.nodes[it.source];
        depth = std::max(depth, it.depth);
        if (plan.collapse[it.source]) {
            const uint32_t first = static_cast<uint32_t>(slots.size());
            gather_slots(bvh, it.source, slots);
            out.nodes.push_back(BvhNode{node.bounds, first, kLeafFlag | (static_cast<uint32_t>(slots.size()) - first)});
            continue;
        }
        out.nodes.push_back(BvhNode{node.bounds, 0, 0});
        stack.push_back({node.right(), here, it.depth + 1, true});
        stack.push_back({node.left(), here, it.depth + 1, false});
    }
    out.prim_ids.resize(slots.size());
    out.triangles.resize(slots.size());
    for (size_t k = 0; k < slots.size(); ++k) {
        out.prim_ids[k] = bvh.prim_ids[slots[k]];
        out.triangles[k] = bvh.triangles[slots[k]];
    }
    out.depth_bound = depth;
    cpu::build_trace_layout(out);
    timer.end("collapse");
    return out;
}

WideStats wide_stats(const WideBvh& wide) {
    WideStats s;
    if (wide.nodes.empty()) return s;
    s.nodes = wide.nodes.size();
    s.bytes = wide.nodes.size() * sizeof(WideNode) + wide.triangles.size() * sizeof(PackedTriangle) +
              wide.prim_ids.size() * sizeof(uint32_t);
    auto node_box = [](const WideNode& n) {
        Aabb box = core::empty_aabb();
        for (uint32_t k = 0; k < WideNode::kMaxWidth; ++k) {
            if (n.child[k] != WideNode::kInvalidChild) box = core::merge(box, n.bounds[k]);
        }
        return box;
    };
    double inner = 0, leaf = 0, children = 0;
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0, 0}};
    while (!stack.empty()) {
        const auto [id, depth] = stack.back();
        stack.pop_back();
        const WideNode& n = wide.nodes[id];
        inner += core::surface_area(node_box(n));
        s.max_depth = std::max(s.max_depth, depth);
        for (uint32_t k = 0; k < WideNode::kMaxWidth; ++k) {
            if (n.child[k] == WideNode::kInvalidChild) continue;
            ++children;
            if (n.count[k] > 0) {
                ++s.leaves;
                leaf += double(core::surface_area(n.bounds[k])) * n.count[k];
                s.max_depth = std::max(s.max_depth, depth + 1);
            } else {
                stack.push_back({n.child[k], depth + 1});
            }
        }
    }
    const double root = core::surface_area(node_box(wide.nodes[0]));
    s.sah_cost = root > 0 ? (kSahCostInternal * inner + kSahCostTriangle * leaf) / root : 0.0;
    s.mean_children = children / double(s.nodes);
    return s;
}

void validate_wide_bvh(const WideBvh& wide, const Mesh& mesh) {
    const size_t n_prims = mesh.triangles.size();
    if (wide.nodes.empty()) throw Error("wide BVH has no nodes");
    if (wide.triangles.size() != n_prims || wide.prim_ids.size() != n_prims) throw Error("wide BVH: triangle count differs from the mesh");
    std::vector<uint8_t> seen_node(wide.nodes.size(), 0), seen_slot(n_prims, 0);
    // Returns the box of everything under a child, checking containment on the way.
    std::vector<uint32_t> order;  // wide nodes in discovery order; boxes checked bottom-up after
    std::vector<uint32_t> stack{0};
    seen_node[0] = 1;
    while (!stack.empty()) {
        const uint32_t id = stack.back();
        stack.pop_back();
        order.push_back(id);
        const WideNode& n = wide.nodes[id];
        uint32_t used = 0;
        for (uint32_t k = 0; k < WideNode::kMaxWidth; ++k) {
            if (n.child[k] == WideNode::kInvalidChild) continue;
            if (k >= wide.width) throw Error("wide node " + std::to_string(id) + ": child in slot " + std::to_string(k) + " beyond the width");
            ++used;
            if (n.count[k] > 0) {
                if (!(n.child[k] & kLeafFlag)) throw Error("wide node " + std::to_string(id) + ": leaf child without the leaf flag");
                const uint64_t first = n.child[k] & ~kLeafFlag;
                if (first + n.count[k] > n_prims) throw Error("wide node " + std::to_string(id) + ": leaf range out of bounds");
                for (uint64_t s = first; s < first + n.count[k]; ++s) {
                    if (seen_slot[s]) throw Error("wide BVH: slot " + std::to_string(s) + " in two leaves");
                    seen_slot[s] = 1;
                    const PackedTriangle& t = wide.triangles[s];
                    if (!core::contains(n.bounds[k], core::triangle_bounds(t.v0, t.v1, t.v2))) {
                        throw Error("wide node " + std::to_string(id) + ": leaf box does not contain triangle " + std::to_string(t.id));
                    }
                }
            } else {
                const uint32_t c = n.child[k];
                if (c >= wide.nodes.size() || seen_node[c]) throw Error("wide node " + std::to_string(id) + ": bad or repeated child " + std::to_string(c));
                seen_node[c] = 1;
                const WideNode& cn = wide.nodes[c];
                for (uint32_t j = 0; j < WideNode::kMaxWidth; ++j) {
                    if (cn.child[j] != WideNode::kInvalidChild && !core::contains(n.bounds[k], cn.bounds[j])) {
                        throw Error("wide node " + std::to_string(id) + ": child box does not contain grandchild " + std::to_string(j) + " of node " + std::to_string(c));
                    }
                }
                stack.push_back(c);
            }
        }
        if (used == 0) throw Error("wide node " + std::to_string(id) + " has no children");
    }
    if (order.size() != wide.nodes.size()) throw Error(std::to_string(wide.nodes.size() - order.size()) + " wide nodes unreachable");
    for (size_t s = 0; s < n_prims; ++s) {
        if (!seen_slot[s]) throw Error("wide BVH: slot " + std::to_string(s) + " is in no leaf");
    }
}

}  // namespace bvhforge
