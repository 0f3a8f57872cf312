// Devices by name, and what they are.
#include "bvhforge/device.h"

#include <cstdlib>
#include <string>

#include "bvhforge/error.h"
#include "accel/backend.h"
#include "accel/cpu_info.h"

namespace bvhforge {

Device parse_device(const std::string& text) {
    if (text == "cpu") return Device::cpu();
    if (text == "auto") return cuda_available() ? Device::cuda(0) : Device::cpu();
    if (text == "cuda" || text.rfind("cuda:", 0) == 0) {
        int id = 0;
        if (text.size() > 5) {
            char* end = nullptr;
            const long v = std::strtol(text.c_str() + 5, &end, 10);
            if (end == text.c_str() + 5 || *end || v < 0 || v > 1023) throw Error("device '" + text + "': bad device number");
            id = static_cast<int>(v);
        }
        std::string why;
        if (!cuda_available(&why)) throw Error("device '" + text + "': " + why);
        if (id >= cuda_device_count()) {
            throw Error("device '" + text + "': only " + std::to_string(cuda_device_count()) + " CUDA device(s) present");
        }
        return Device::cuda(id);
    }
    throw Error("unknown device '" + text + "' (expected cpu, cuda, cuda:N or auto)");
}

std::string to_string(const Device& device) {
    return device.is_cpu() ? std::string("cpu") : "cuda:" + std::to_string(device.id);
}

bool cuda_available(std::string* why) { return cuda::available(why); }

int cuda_device_count() { return cuda::device_count(); }

std::string device_description(const Device& device) {
    return device.is_cpu() ? cpu_description() : cuda::device_description(device.id);
}

}  // namespace bvhforge
