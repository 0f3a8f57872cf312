// Device memory the module hands to frameworks that cannot lend it a writable buffer (JAX): a
// fresh cudaMalloc'd array whose owner frees it when the framework lets go.
#pragma once

#include <nanobind/nanobind.h>

void bind_device_memory(nanobind::module_& m);
