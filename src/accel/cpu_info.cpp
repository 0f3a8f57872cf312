#include "accel/cpu_info.h"

#include <omp.h>

#include <fstream>
#include <string>

namespace bvhforge {

int cpu_threads() { return omp_get_max_threads(); }

std::string cpu_description() {
    std::ifstream in("/proc/cpuinfo");
    std::string line, model = "unknown CPU";
    while (std::getline(in, line)) {
        if (line.rfind("model name", 0) == 0) {
            const size_t colon = line.find(':');
            if (colon != std::string::npos) model = line.substr(colon + 2);
            break;
        }
    }
    return model + " (" + std::to_string(cpu_threads()) + " threads)";
}

}  // namespace bvhforge
