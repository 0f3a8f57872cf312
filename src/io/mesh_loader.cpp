// PLACEHOLDER until the loaders land.
#include "bvhforge/error.h"
#include "bvhforge/mesh.h"

namespace bvhforge {

Mesh load_mesh(const std::string& path) { throw Error(located(path, 0, "loaders not implemented yet")); }

}  // namespace bvhforge
