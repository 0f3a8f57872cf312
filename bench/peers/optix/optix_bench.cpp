// optix_bench: OptiX 9.0 on bvhforge's standard workload, to compare with `bvhforge bench` on the
// same card in the same session (README.md). Same scenes and cameras (bvhforge's loaders), same
// rays (the OptiX programs run bvhforge's core::render_pixel), same metrics:
//   GAS builds  fast-build (PREFER_FAST_BUILD) and fast-trace (PREFER_FAST_TRACE | ALLOW_COMPACTION,
//               then compacted; compaction timed apart), geometry already on the device, median of
//               --repeat builds after a warm-up, CUDA events; GAS and temp bytes
//   frame       MRays/s = W * H * 8 / median frame time (one optixLaunch: primary + 8 AO rays per
//               pixel), AO mode opaque and/or ignore, on each GAS; hit fraction and mean AO
//   primary     MRays/s = W * H / median time of a primary-only launch
//   optix_bench [SCENE...] [--shared DIR] [--json FILE] [--repeat N] [--ao opaque|ignore|both]
//               [--check] [--face-ids FILE]
// Exit status: 0 done, 1 an error (named), 2 OptiX unavailable (optixInit failed).
#include <cuda_runtime.h>
#include <dlfcn.h>
#include <optix.h>
#include <optix_function_table_definition.h>
#include <optix_stack_size.h>
#include <optix_stubs.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "bvhf_git_version.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/mesh_io.h"
#include "bvhforge/tools/output_files.h"
#include "bvhforge/tools/scene.h"
#include "optix_params.h"
#include "optix_programs_ir.h"  // generated: optix_programs_ir[], the OptiX IR of optix_programs.cu
#include "report/json.h"

using namespace bvhforge;
using bvhf_optix::Params;

namespace {

constexpr uint32_t kAoSamples = 8;  // the course's frame metric
constexpr int kFrameWarmups = 2;

// ---- checked calls -------------------------------------------------------------------------------
void cuda_check(cudaError_t e, const char* call) {
    if (e != cudaSuccess) throw Error(std::string(call) + " failed: " + cudaGetErrorName(e) + ": " + cudaGetErrorString(e));
}
void optix_check(OptixResult r, const char* call, const char* log = nullptr) {
    if (r == OPTIX_SUCCESS) return;
    std::string m = std::string(call) + " failed: " + optixGetErrorName(r) + ": " + optixGetErrorString(r);
    if (log && *log) m += "\nOptiX log: " + std::string(log);
    throw Error(m);
}
#define CUDA_CHECK(call) cuda_check((call), #call)
#define OPTIX_CHECK(call) optix_check((call), #call)
// The calls that take a log (module, program groups, pipeline) write it to g_log.
char g_log[16384];
size_t g_log_size = 0;
#define OPTIX_CHECK_LOG(call)             \
    do {                                  \
        g_log[0] = 0;                     \
        g_log_size = sizeof g_log;        \
        optix_check((call), #call, g_log); \
    } while (0)

/// Device memory, freed with the object; cudaMalloc aligns to 256 bytes (OptiX needs 128).
class DeviceBuffer {
public:
    DeviceBuffer() = default;
    explicit DeviceBuffer(size_t bytes) { reserve(bytes); }
    DeviceBuffer(const void* host, size_t bytes) {
        reserve(bytes);
        CUDA_CHECK(cudaMemcpy(ptr_, host, bytes, cudaMemcpyHostToDevice));
    }
    DeviceBuffer(DeviceBuffer&& o) noexcept : ptr_(std::exchange(o.ptr_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
    DeviceBuffer& operator=(DeviceBuffer&& o) noexcept {
        std::swap(ptr_, o.ptr_);
        std::swap(bytes_, o.bytes_);
        return *this;
    }
    ~DeviceBuffer() { release(); }
    /// At least `bytes` of capacity; the contents are lost when it grows.
    void reserve(size_t bytes) {
        if (ptr_ && bytes <= bytes_) return;
        release();
        CUDA_CHECK(cudaMalloc(&ptr_, std::max<size_t>(bytes, 1)));
        bytes_ = bytes;
    }
    void release() {
        if (ptr_) cudaFree(ptr_);
        ptr_ = nullptr;
        bytes_ = 0;
    }
    CUdeviceptr dptr() const { return reinterpret_cast<CUdeviceptr>(ptr_); }
    template <class T>
    T* as() const { return static_cast<T*>(ptr_); }
    template <class T>
    std::vector<T> download(size_t count) const {
        std::vector<T> out(count);
        CUDA_CHECK(cudaMemcpy(out.data(), ptr_, count * sizeof(T), cudaMemcpyDeviceToHost));
        return out;
    }

private:
    void* ptr_ = nullptr;
    size_t bytes_ = 0;
};

/// Milliseconds of the work enqueued by `work` on the stream, between two CUDA events.
class GpuTimer {
public:
    explicit GpuTimer(cudaStream_t stream) : stream_(stream) {
        CUDA_CHECK(cudaEventCreate(&start_));
        CUDA_CHECK(cudaEventCreate(&stop_));
    }
    ~GpuTimer() {
        cudaEventDestroy(start_);
        cudaEventDestroy(stop_);
    }
    template <class Work>
    double ms(Work&& work) {
        CUDA_CHECK(cudaEventRecord(start_, stream_));
        work();
        CUDA_CHECK(cudaEventRecord(stop_, stream_));
        CUDA_CHECK(cudaEventSynchronize(stop_));  // also reports a failed launch
        float t = 0;
        CUDA_CHECK(cudaEventElapsedTime(&t, start_, stop_));
        return t;
    }

private:
    cudaStream_t stream_;
    cudaEvent_t start_ = nullptr, stop_ = nullptr;
};

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// ---- the card ------------------------------------------------------------------------------------
/// The display driver's version: NVML when it loads, else /proc, else the CUDA driver API version.
std::string driver_version() {
    if (void* nvml = dlopen("libnvidia-ml.so.1", RTLD_NOW)) {
        using Init = int (*)();
        using Get = int (*)(char*, unsigned);
        const auto init = reinterpret_cast<Init>(dlsym(nvml, "nvmlInit_v2"));
        const auto get = reinterpret_cast<Get>(dlsym(nvml, "nvmlSystemGetDriverVersion"));
        const auto shutdown = reinterpret_cast<Init>(dlsym(nvml, "nvmlShutdown"));
        char buf[96] = {};
        std::string v;
        if (init && get && init() == 0) {
            if (get(buf, sizeof buf) == 0) v = buf;
            if (shutdown) shutdown();
        }
        dlclose(nvml);
        if (!v.empty()) return v;
    }
    std::ifstream proc("/proc/driver/nvidia/version");
    std::string line;
    if (std::getline(proc, line) && line.find("Kernel Module") != std::string::npos) {
        std::istringstream in(line.substr(line.find("Kernel Module") + 13));
        std::string v;
        if (in >> v) return v;
    }
    int api = 0;
    cudaDriverGetVersion(&api);
    return "unknown (CUDA driver API " + std::to_string(api / 1000) + "." + std::to_string(api % 1000 / 10) + ")";
}

std::string today() {
    const std::time_t now = std::time(nullptr);
    char buf[16];
    std::strftime(buf, sizeof buf, "%Y-%m-%d", std::localtime(&now));
    return buf;
}

// ---- arguments -----------------------------------------------------------------------------------
struct Args {
    std::vector<std::string> scenes;
    std::string shared, json, face_ids;
    int repeat = 10;
    bool opaque = true, ignore = true, check = false;
};

const char* kUsage =
    "usage: optix_bench [SCENE...] [--shared DIR] [--json FILE] [--repeat N] [--ao opaque|ignore|both]\n"
    "                   [--check] [--face-ids FILE]\n"
    "  SCENE       standard-workload names (default: sponza bunny sanfrancisco dragon dragon9)\n"
    "  --shared    the shared data folder (default $BVHF_SHARED_DIR, else the checkout's ../shared)\n"
    "  --repeat    builds and frames timed per median (default 10)\n"
    "  --ao        AO rays: opaque (what an OptiX user writes), ignore (skip the primary's triangle,\n"
    "              as bvhforge does), both (default)\n"
    "  --check     compare face ids between launches and GASes\n"
    "  --face-ids  with --check (implied): the primary launch's face ids on the fast-trace GAS, raw\n"
    "              int32, W*H row by row, -1 background; {scene} in FILE is replaced by the scene name,\n"
    "              else with several scenes -SCENE goes before the extension\n";

Args parse(int argc, char** argv) {
    Args a;
    const char* env = std::getenv("BVHF_SHARED_DIR");
    a.shared = env && *env ? env : BVHF_SOURCE_DIR "/../shared";
    for (int i = 1; i < argc; ++i) {
        const std::string k = argv[i];
        const auto next = [&]() -> std::string {
            if (i + 1 >= argc) throw Error(k + " needs a value");
            return argv[++i];
        };
        if (k == "--help" || k == "-h") {
            std::fputs(kUsage, stdout);
            std::exit(0);
        } else if (k == "--shared") a.shared = next();
        else if (k == "--json") a.json = next();
        else if (k == "--face-ids") {
            a.face_ids = next();
            a.check = true;
        } else if (k == "--check") a.check = true;
        else if (k == "--repeat") {
            const std::string v = next();
            char* end = nullptr;
            const long n = std::strtol(v.c_str(), &end, 10);
            if (v.empty() || *end || n < 1 || n > 100000) throw Error("--repeat needs a count >= 1, got '" + v + "'");
            a.repeat = static_cast<int>(n);
        } else if (k == "--ao") {
            const std::string v = next();
            if (v != "opaque" && v != "ignore" && v != "both") throw Error("--ao must be opaque, ignore or both, got '" + v + "'");
            a.opaque = v != "ignore";
            a.ignore = v != "opaque";
        } else if (!k.empty() && k[0] == '-') throw Error("unknown option " + k + "\n" + kUsage);
        else a.scenes.push_back(k);
    }
    if (a.scenes.empty()) a.scenes = {"sponza", "bunny", "sanfrancisco", "dragon", "dragon9"};
    for (const std::string& s : a.scenes) {
        if (!find_workload_scene(s)) {
            std::string names;
            for (const WorkloadScene& w : standard_workload()) names += " " + w.name;
            throw Error("no standard-workload scene '" + s + "' (the workload:" + names + ")");
        }
    }
    return a;
}

std::string face_id_path(const Args& a, const std::string& scene) {
    std::string p = a.face_ids;
    if (const size_t at = p.find("{scene}"); at != std::string::npos) return p.replace(at, 7, scene);
    if (a.scenes.size() < 2) return p;
    const size_t slash = p.find_last_of('/'), dot = p.find_last_of('.');
    const size_t at = dot != std::string::npos && (slash == std::string::npos || dot > slash) ? dot : p.size();
    return p.insert(at, "-" + scene);
}

// ---- OptiX: context, programs, pipelines, shader binding tables -----------------------------------
enum Group { kFrameOpaque, kFrameIgnore, kPrimary, kMiss, kHitOpaque, kHitIgnore, kGroups };
enum Sbt { kSbtFrameOpaque, kSbtFrameIgnore, kSbtPrimary, kSbts };

void log_callback(unsigned level, const char* tag, const char* message, void*) {
    std::fprintf(stderr, "[OptiX %u][%s] %s\n", level, tag, message);
}

OptixPipelineCompileOptions pipeline_compile_options() {
    OptixPipelineCompileOptions o{};
    o.usesMotionBlur = 0;
    o.traversableGraphFlags = OPTIX_TRAVERSABLE_GRAPH_FLAG_ALLOW_SINGLE_GAS;
    o.numPayloadValues = 2;    // triangle id or kMissed; t bits or the id to ignore
    o.numAttributeValues = 2;  // the triangle barycentrics (unused)
    o.exceptionFlags = OPTIX_EXCEPTION_FLAG_NONE;
    o.pipelineLaunchParamsVariableName = "params";
    o.usesPrimitiveTypeFlags = OPTIX_PRIMITIVE_TYPE_FLAGS_TRIANGLE;
    return o;
}

struct SbtRecord {
    alignas(OPTIX_SBT_RECORD_ALIGNMENT) char header[OPTIX_SBT_RECORD_HEADER_SIZE];
};

struct Optix {
    OptixDeviceContext context = nullptr;
    OptixModule module = nullptr;
    OptixProgramGroup groups[kGroups] = {};
    OptixPipeline opaque = nullptr;  // frame_opaque, primary, miss, hit group without any-hit
    OptixPipeline ignore = nullptr;  // frame_ignore, miss, hit group with the ignoring any-hit
    DeviceBuffer records;            // one header-only SBT record per group
    OptixShaderBindingTable sbt[kSbts] = {};
    unsigned rtcore_version = 0;

    Optix() = default;
    Optix(const Optix&) = delete;
    Optix& operator=(const Optix&) = delete;
    ~Optix() {
        if (ignore) optixPipelineDestroy(ignore);
        if (opaque) optixPipelineDestroy(opaque);
        for (OptixProgramGroup g : groups) {
            if (g) optixProgramGroupDestroy(g);
        }
        if (module) optixModuleDestroy(module);
        if (context) optixDeviceContextDestroy(context);
    }
};

OptixPipeline make_pipeline(Optix& o, const OptixPipelineCompileOptions& pco, std::vector<OptixProgramGroup> groups) {
    OptixPipelineLinkOptions plo{};
    plo.maxTraceDepth = 1;  // rays from the raygen program only
    OptixPipeline p = nullptr;
    OPTIX_CHECK_LOG(optixPipelineCreate(o.context, &pco, &plo, groups.data(), static_cast<unsigned>(groups.size()), g_log,
                                        &g_log_size, &p));
    OptixStackSizes sizes{};
    for (OptixProgramGroup g : groups) OPTIX_CHECK(optixUtilAccumulateStackSizes(g, &sizes, p));
    unsigned dc_traversal = 0, dc_state = 0, continuation = 0;
    OPTIX_CHECK(optixUtilComputeStackSizes(&sizes, 1, 0, 0, &dc_traversal, &dc_state, &continuation));
    OPTIX_CHECK(optixPipelineSetStackSize(p, dc_traversal, dc_state, continuation, 1));  // one GAS, depth 1
    return p;
}

void create_optix(Optix& o) {
    OptixDeviceContextOptions options{};
    options.logCallbackFunction = log_callback;
    options.logCallbackLevel = 3;  // fatal, errors and warnings (4 adds status messages)
    CUDA_CHECK(cudaFree(nullptr));  // the primary context, current on this thread
    OPTIX_CHECK(optixDeviceContextCreate(nullptr, &options, &o.context));
    OPTIX_CHECK(optixDeviceContextGetProperty(o.context, OPTIX_DEVICE_PROPERTY_RTCORE_VERSION, &o.rtcore_version,
                                              sizeof o.rtcore_version));

    OptixModuleCompileOptions mco{};
    mco.maxRegisterCount = OPTIX_COMPILE_DEFAULT_MAX_REGISTER_COUNT;
    mco.optLevel = OPTIX_COMPILE_OPTIMIZATION_DEFAULT;
    mco.debugLevel = OPTIX_COMPILE_DEBUG_LEVEL_DEFAULT;
    const OptixPipelineCompileOptions pco = pipeline_compile_options();
    OPTIX_CHECK_LOG(optixModuleCreate(o.context, &mco, &pco, reinterpret_cast<const char*>(optix_programs_ir),
                                      sizeof optix_programs_ir, g_log, &g_log_size, &o.module));

    OptixProgramGroupDesc desc[kGroups] = {};
    const auto raygen = [&](Group g, const char* entry) {
        desc[g].kind = OPTIX_PROGRAM_GROUP_KIND_RAYGEN;
        desc[g].raygen.module = o.module;
        desc[g].raygen.entryFunctionName = entry;
    };
    raygen(kFrameOpaque, "__raygen__frame_opaque");
    raygen(kFrameIgnore, "__raygen__frame_ignore");
    raygen(kPrimary, "__raygen__primary");
    desc[kMiss].kind = OPTIX_PROGRAM_GROUP_KIND_MISS;
    desc[kMiss].miss.module = o.module;
    desc[kMiss].miss.entryFunctionName = "__miss__ray";
    for (Group g : {kHitOpaque, kHitIgnore}) {
        desc[g].kind = OPTIX_PROGRAM_GROUP_KIND_HITGROUP;
        desc[g].hitgroup.moduleCH = o.module;
        desc[g].hitgroup.entryFunctionNameCH = "__closesthit__primary";
    }
    desc[kHitIgnore].hitgroup.moduleAH = o.module;
    desc[kHitIgnore].hitgroup.entryFunctionNameAH = "__anyhit__ao_ignore";
    OptixProgramGroupOptions pgo{};
    OPTIX_CHECK_LOG(optixProgramGroupCreate(o.context, desc, kGroups, &pgo, g_log, &g_log_size, o.groups));

    o.opaque = make_pipeline(o, pco, {o.groups[kFrameOpaque], o.groups[kPrimary], o.groups[kMiss], o.groups[kHitOpaque]});
    o.ignore = make_pipeline(o, pco, {o.groups[kFrameIgnore], o.groups[kMiss], o.groups[kHitIgnore]});

    SbtRecord records[kGroups];
    for (int g = 0; g < kGroups; ++g) OPTIX_CHECK(optixSbtRecordPackHeader(o.groups[g], records[g].header));
    o.records = DeviceBuffer(records, sizeof records);
    const auto at = [&](int g) { return o.records.dptr() + g * sizeof(SbtRecord); };
    const auto table = [&](Group raygen_group, Group hit_group) {
        OptixShaderBindingTable s{};
        s.raygenRecord = at(raygen_group);
        s.missRecordBase = at(kMiss);
        s.missRecordStrideInBytes = sizeof(SbtRecord);
        s.missRecordCount = 1;
        s.hitgroupRecordBase = at(hit_group);
        s.hitgroupRecordStrideInBytes = sizeof(SbtRecord);
        s.hitgroupRecordCount = 1;
        return s;
    };
    o.sbt[kSbtFrameOpaque] = table(kFrameOpaque, kHitOpaque);
    o.sbt[kSbtFrameIgnore] = table(kFrameIgnore, kHitIgnore);
    o.sbt[kSbtPrimary] = table(kPrimary, kHitOpaque);
}

// ---- GAS builds ----------------------------------------------------------------------------------
/// The mesh on the device as one triangle build input (opaque: no any-hit unless a ray enforces it).
struct Geometry {
    DeviceBuffer vertices, indices;
    CUdeviceptr vertex_buffer = 0;  // the build input points at it
    unsigned flags = OPTIX_GEOMETRY_FLAG_DISABLE_ANYHIT;
    OptixBuildInput input{};

    explicit Geometry(const Mesh& mesh)
        : vertices(mesh.vertices.data(), mesh.vertices.size() * sizeof(Vec3)),
          indices(mesh.triangles.data(), mesh.triangles.size() * sizeof(TriangleIndices)) {
        vertex_buffer = vertices.dptr();
        input.type = OPTIX_BUILD_INPUT_TYPE_TRIANGLES;
        OptixBuildInputTriangleArray& t = input.triangleArray;
        t.vertexBuffers = &vertex_buffer;
        t.numVertices = static_cast<unsigned>(mesh.vertices.size());
        t.vertexFormat = OPTIX_VERTEX_FORMAT_FLOAT3;
        t.vertexStrideInBytes = sizeof(Vec3);  // bvhforge's packed 12-byte vertices, as a caller holds them
        t.indexBuffer = indices.dptr();
        t.numIndexTriplets = static_cast<unsigned>(mesh.triangles.size());
        t.indexFormat = OPTIX_INDICES_FORMAT_UNSIGNED_INT3;
        t.indexStrideInBytes = sizeof(TriangleIndices);
        t.flags = &flags;
        t.numSbtRecords = 1;
    }
    Geometry(const Geometry&) = delete;
    Geometry& operator=(const Geometry&) = delete;
};

struct Gas {
    const char* name = "";
    double build_ms = 0, compact_ms = 0;  // medians
    size_t temp_bytes = 0, output_bytes = 0, gas_bytes = 0;
    DeviceBuffer buffer;  // the GAS traced
    OptixTraversableHandle handle = 0;
};

Gas build_fast_build(const Optix& o, cudaStream_t stream, GpuTimer& timer, const Geometry& geometry, int repeat) {
    Gas gas;
    gas.name = "fast_build";
    OptixAccelBuildOptions options{};
    options.buildFlags = OPTIX_BUILD_FLAG_PREFER_FAST_BUILD;
    options.operation = OPTIX_BUILD_OPERATION_BUILD;
    OptixAccelBufferSizes sizes{};
    OPTIX_CHECK(optixAccelComputeMemoryUsage(o.context, &options, &geometry.input, 1, &sizes));
    DeviceBuffer temp(sizes.tempSizeInBytes);
    gas.buffer.reserve(sizes.outputSizeInBytes);
    std::vector<double> ms;
    for (int k = 0; k <= repeat; ++k) {  // k = 0: the warm-up
        const double t = timer.ms([&] {
            OPTIX_CHECK(optixAccelBuild(o.context, stream, &options, &geometry.input, 1, temp.dptr(), sizes.tempSizeInBytes,
                                        gas.buffer.dptr(), sizes.outputSizeInBytes, &gas.handle, nullptr, 0));
        });
        if (k) ms.push_back(t);
    }
    gas.build_ms = median(ms);
    gas.temp_bytes = sizes.tempSizeInBytes;
    gas.output_bytes = gas.gas_bytes = sizes.outputSizeInBytes;
    return gas;
}

Gas build_fast_trace(const Optix& o, cudaStream_t stream, GpuTimer& timer, const Geometry& geometry, int repeat) {
    Gas gas;
    gas.name = "fast_trace";
    OptixAccelBuildOptions options{};
    options.buildFlags = OPTIX_BUILD_FLAG_PREFER_FAST_TRACE | OPTIX_BUILD_FLAG_ALLOW_COMPACTION;
    options.operation = OPTIX_BUILD_OPERATION_BUILD;
    OptixAccelBufferSizes sizes{};
    OPTIX_CHECK(optixAccelComputeMemoryUsage(o.context, &options, &geometry.input, 1, &sizes));
    DeviceBuffer temp(sizes.tempSizeInBytes), full(sizes.outputSizeInBytes), compacted_size(sizeof(uint64_t));
    OptixAccelEmitDesc emit{};
    emit.type = OPTIX_PROPERTY_TYPE_COMPACTED_SIZE;
    emit.result = compacted_size.dptr();
    std::vector<double> build_ms, compact_ms;
    for (int k = 0; k <= repeat; ++k) {  // k = 0: the warm-up
        OptixTraversableHandle full_handle = 0;
        const double b = timer.ms([&] {
            OPTIX_CHECK(optixAccelBuild(o.context, stream, &options, &geometry.input, 1, temp.dptr(), sizes.tempSizeInBytes,
                                        full.dptr(), sizes.outputSizeInBytes, &full_handle, &emit, 1));
        });
        const uint64_t bytes = compacted_size.download<uint64_t>(1)[0];
        gas.buffer.reserve(bytes);
        const double c = timer.ms([&] {
            OPTIX_CHECK(optixAccelCompact(o.context, stream, full_handle, gas.buffer.dptr(), bytes, &gas.handle));
        });
        gas.gas_bytes = bytes;
        if (k) {
            build_ms.push_back(b);
            compact_ms.push_back(c);
        }
    }
    gas.build_ms = median(build_ms);
    gas.compact_ms = median(compact_ms);
    gas.temp_bytes = sizes.tempSizeInBytes;
    gas.output_bytes = sizes.outputSizeInBytes;
    return gas;
}

// ---- launches ------------------------------------------------------------------------------------
class Launcher {
public:
    Launcher(cudaStream_t stream, GpuTimer& timer, uint32_t width, uint32_t height)
        : stream_(stream), timer_(timer), width_(width), height_(height), params_(sizeof(Params)) {}
    /// One launch of the raygen program of `sbt`; milliseconds between events around optixLaunch.
    double run(OptixPipeline pipeline, const OptixShaderBindingTable& sbt, const Params& p) {
        CUDA_CHECK(cudaMemcpyAsync(params_.as<void>(), &p, sizeof p, cudaMemcpyHostToDevice, stream_));
        return timer_.ms([&] {
            OPTIX_CHECK(optixLaunch(pipeline, stream_, params_.dptr(), sizeof(Params), &sbt, width_, height_, 1));
        });
    }
    /// Median of `repeat` launches after kFrameWarmups, outputs not written (as bvhforge's timed frames).
    double median_ms(OptixPipeline pipeline, const OptixShaderBindingTable& sbt, Params p, int repeat) {
        p.face_ids = nullptr;
        p.t = p.ao = nullptr;
        std::vector<double> ms;
        for (int k = 0; k < kFrameWarmups + repeat; ++k) {
            const double t = run(pipeline, sbt, p);
            if (k >= kFrameWarmups) ms.push_back(t);
        }
        return median(ms);
    }

private:
    cudaStream_t stream_;
    GpuTimer& timer_;
    uint32_t width_, height_;
    DeviceBuffer params_;
};

struct FrameStats {
    double hit_fraction = 0, mean_ao_hit = 0, mean_ao = 0;  // mean_ao over all pixels, background 1
};

FrameStats summarize(const std::vector<int32_t>& face, const std::vector<float>& ao) {
    FrameStats s;
    size_t hits = 0;
    double ao_hit = 0, ao_all = 0;
    for (size_t p = 0; p < face.size(); ++p) {
        const double a = ao.empty() ? 1.0 : ao[p];
        ao_all += a;
        if (face[p] >= 0) {
            ++hits;
            ao_hit += a;
        }
    }
    s.hit_fraction = face.empty() ? 0 : double(hits) / double(face.size());
    s.mean_ao_hit = hits ? ao_hit / double(hits) : 0;
    s.mean_ao = face.empty() ? 0 : ao_all / double(face.size());
    return s;
}

size_t count_differences(const std::vector<int32_t>& a, const std::vector<int32_t>& b) {
    size_t n = 0;
    for (size_t p = 0; p < a.size(); ++p) n += a[p] != b[p];
    return n;
}

Camera workload_camera(const WorkloadScene& ws, const Scene& scene, const std::string& shared) {
    if (!ws.camera.empty()) return load_meshlab_camera(shared + "/" + ws.camera);
    // As `bvhforge bench` frames the procedural scenes: their suggested view, 1920 x 1080.
    if (scene.suggested_view) return camera_from_look_at(*scene.suggested_view, 1920, 1080);
    return camera_framing(mesh_stats(scene.mesh).bounds, 1920, 1080);
}

struct TraceRow {
    std::string scene, gas, ao;
    uint32_t width, height;
    double frame_ms, primary_ms;
    FrameStats stats;
};

}  // namespace

int main(int argc, char** argv) {
    Args args;
    try {
        args = parse(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "optix_bench: %s\n", e.what());
        return 1;
    }
    if (const OptixResult r = optixInit(); r != OPTIX_SUCCESS) {
        std::fprintf(stderr,
                     "optix_bench: optixInit failed: %s: %s\n  no OptiX %d.%d support in this driver (libnvoptix.so.1 "
                     "missing, or a driver older than OptiX %d.%d needs, ABI %d)\n",
                     optixGetErrorName(r), optixGetErrorString(r), OPTIX_VERSION / 10000, OPTIX_VERSION % 10000 / 100,
                     OPTIX_VERSION / 10000, OPTIX_VERSION % 10000 / 100, OPTIX_ABI_VERSION);
        return 2;
    }
    try {
        CUDA_CHECK(cudaSetDevice(0));
        cudaDeviceProp prop{};
        CUDA_CHECK(cudaGetDeviceProperties(&prop, 0));
        int runtime = 0, driver_api = 0;
        CUDA_CHECK(cudaRuntimeGetVersion(&runtime));
        CUDA_CHECK(cudaDriverGetVersion(&driver_api));
        const std::string driver = driver_version();
        Optix optix;
        create_optix(optix);
        cudaStream_t stream = nullptr;
        CUDA_CHECK(cudaStreamCreate(&stream));
        GpuTimer timer(stream);
        char optix_version[32];
        std::snprintf(optix_version, sizeof optix_version, "%d.%d.%d", OPTIX_VERSION / 10000, OPTIX_VERSION % 10000 / 100,
                      OPTIX_VERSION % 100);

        std::printf("optix_bench (bvhforge %s), %s: %s, driver %s, CUDA runtime %d.%d, OptiX %s (ABI %d, RT core %u)\n",
                    BVHF_GIT_COMMIT, today().c_str(), prop.name, driver.c_str(), runtime / 1000, runtime % 1000 / 10,
                    optix_version, OPTIX_ABI_VERSION, optix.rtcore_version);
        std::printf("median of %d builds (after 1 warm-up) and %d launches (after %d warm-ups); frame metric = W*H*%u AO "
                    "rays / frame time\n",
                    args.repeat, args.repeat, kFrameWarmups, kAoSamples);

        JsonWriter json;
        json.begin_object();
        json.value("tool", "optix_bench").value("bvhforge_commit", BVHF_GIT_COMMIT).value("date", today());
        json.value("hardware", prop.name).value("driver", driver);
        json.value("cuda_driver_api", uint64_t(driver_api)).value("cuda_runtime", uint64_t(runtime));
        json.value("optix_version", optix_version).value("optix_abi", uint64_t(OPTIX_ABI_VERSION));
        json.value("rtcore_version", uint64_t(optix.rtcore_version));
        json.value("ao_samples", uint64_t(kAoSamples)).value("repeat", uint64_t(args.repeat));
        json.value("vertex_format", "float3, 12-byte stride; uint3 indices");
        json.begin_array("results");

        std::vector<TraceRow> rows;
        std::vector<std::string> build_lines;
        for (const std::string& name : args.scenes) {
            const WorkloadScene& ws = *find_workload_scene(name);
            const Scene scene = load_workload_scene(ws, args.shared);
            const Camera camera = workload_camera(ws, scene, args.shared);
            check_camera(camera);
            const uint64_t tris = scene.mesh.triangles.size();
            const size_t pixels = size_t(camera.width) * camera.height;
            std::printf("\n%s: %llu triangles, %zu vertices, camera %u x %u\n", name.c_str(), (unsigned long long)tris,
                        scene.mesh.vertices.size(), camera.width, camera.height);
            std::fflush(stdout);

            const Geometry geometry(scene.mesh);
            Gas gases[2] = {build_fast_trace(optix, stream, timer, geometry, args.repeat),
                            build_fast_build(optix, stream, timer, geometry, args.repeat)};
            json.begin_object();
            json.value("scene", name).value("triangles", tris).value("vertices", uint64_t(scene.mesh.vertices.size()));
            json.value("tiled", ws.tile > 1).value("width", uint64_t(camera.width)).value("height", uint64_t(camera.height));
            json.value("camera", ws.camera.empty() ? std::string("automatic") : ws.camera);
            json.begin_array("gas");
            for (const Gas& g : gases) {
                const double total = g.build_ms + g.compact_ms;
                char line[256];
                std::snprintf(line, sizeof line, "%-14s %10llu %-10s %9.3f %9.3f %9.3f %9.1f %9.2f %7.1f %9.2f", name.c_str(),
                              (unsigned long long)tris, g.name, g.build_ms, g.compact_ms, total, tris / g.build_ms / 1e3,
                              g.gas_bytes / 1e6, double(g.gas_bytes) / tris, g.temp_bytes / 1e6);
                std::printf("  %s\n", line);
                build_lines.push_back(line);
                json.begin_object();
                json.value("build", g.name).value("build_ms_median", g.build_ms).value("build_mtris_per_s", tris / g.build_ms / 1e3);
                json.value("compact_ms_median", g.compact_ms).value("build_and_compact_ms", total);
                json.value("gas_bytes", uint64_t(g.gas_bytes)).value("bytes_per_triangle", double(g.gas_bytes) / tris);
                json.value("output_bytes_uncompacted", uint64_t(g.output_bytes)).value("temp_bytes", uint64_t(g.temp_bytes));
                json.end_object();
            }
            json.end_array();
            std::fflush(stdout);

            DeviceBuffer d_face(pixels * sizeof(int32_t)), d_t(pixels * sizeof(float)), d_ao(pixels * sizeof(float));
            Launcher launcher(stream, timer, camera.width, camera.height);
            Params base{};
            std::memcpy(base.camera, &camera, sizeof camera);
            base.vertices = geometry.vertices.as<const Vec3>();
            base.indices = geometry.indices.as<const TriangleIndices>();
            base.ao_samples = kAoSamples;
            std::vector<int32_t> primary_faces[2];
            json.begin_array("traces");
            for (int gi = 0; gi < 2; ++gi) {
                const Gas& g = gases[gi];
                base.handle = g.handle;
                // Primary rays alone: one launch for the face ids, then the timed ones.
                Params p = base;
                p.face_ids = d_face.as<int32_t>();
                p.t = d_t.as<float>();
                launcher.run(optix.opaque, optix.sbt[kSbtPrimary], p);
                primary_faces[gi] = d_face.download<int32_t>(pixels);
                const double primary_ms = launcher.median_ms(optix.opaque, optix.sbt[kSbtPrimary], base, args.repeat);
                const FrameStats primary_stats = summarize(primary_faces[gi], {});
                for (const bool ignore : {false, true}) {
                    if (ignore ? !args.ignore : !args.opaque) continue;
                    OptixPipeline pipeline = ignore ? optix.ignore : optix.opaque;
                    const OptixShaderBindingTable& sbt = optix.sbt[ignore ? kSbtFrameIgnore : kSbtFrameOpaque];
                    p = base;
                    p.face_ids = d_face.as<int32_t>();
                    p.ao = d_ao.as<float>();
                    launcher.run(pipeline, sbt, p);
                    const std::vector<int32_t> faces = d_face.download<int32_t>(pixels);
                    const FrameStats stats = summarize(faces, d_ao.download<float>(pixels));
                    const double frame_ms = launcher.median_ms(pipeline, sbt, base, args.repeat);
                    const TraceRow row{name, g.name, ignore ? "ignore" : "opaque", camera.width, camera.height, frame_ms,
                                       primary_ms, stats};
                    rows.push_back(row);
                    std::printf("  %-10s AO %-6s frame %8.3f ms %8.1f MRays/s  primary %8.3f ms %8.1f MRays/s  hit %.2f%%  "
                                "AO hit %.4f  AO all %.4f\n",
                                g.name, row.ao.c_str(), frame_ms, pixels * double(kAoSamples) / frame_ms / 1e3, primary_ms,
                                pixels / primary_ms / 1e3, 100 * stats.hit_fraction, stats.mean_ao_hit, stats.mean_ao);
                    if (args.check) {
                        const size_t diff = count_differences(faces, primary_faces[gi]);
                        std::printf("    check: frame vs primary launch face ids: %zu of %zu pixels differ%s\n", diff, pixels,
                                    diff ? "  <-- UNEXPECTED (same rays, same GAS)" : "");
                    }
                    std::fflush(stdout);
                    json.begin_object();
                    json.value("gas", g.name).value("ao", row.ao);
                    json.value("frame_ms_median", frame_ms).value("frame_mrays_per_s", pixels * double(kAoSamples) / frame_ms / 1e3);
                    json.value("primary_ms_median", primary_ms).value("primary_mrays_per_s", pixels / primary_ms / 1e3);
                    json.value("hit_fraction", stats.hit_fraction).value("mean_ao_hit", stats.mean_ao_hit);
                    json.value("mean_ao", stats.mean_ao).value("primary_hit_fraction", primary_stats.hit_fraction);
                    json.end_object();
                }
            }
            json.end_array();
            if (args.check) {
                const size_t diff = count_differences(primary_faces[0], primary_faces[1]);
                std::printf("    check: fast-trace vs fast-build GAS primary face ids: %zu of %zu pixels differ (%.4f%%)\n", diff,
                            pixels, 100.0 * diff / pixels);
                json.value("check_primary_face_id_diff_fast_trace_vs_fast_build", uint64_t(diff));
                if (!args.face_ids.empty()) {
                    const std::string path = face_id_path(args, name);
                    write_file_atomically(path, std::string(reinterpret_cast<const char*>(primary_faces[0].data()),
                                                            pixels * sizeof(int32_t)));
                    std::printf("    wrote %s (int32, %u x %u, fast-trace GAS primary launch)\n", path.c_str(), camera.width,
                                camera.height);
                }
            }
            json.end_object();
        }
        json.end_array();
        json.end_object();

        std::printf("\nGAS builds (ms are medians; MTris/s of the build alone; compaction apart)\n");
        std::printf("%-14s %10s %-10s %9s %9s %9s %9s %9s %7s %9s\n", "scene", "triangles", "build", "build ms", "compact",
                    "total ms", "MTris/s", "GAS MB", "B/tri", "temp MB");
        for (const std::string& line : build_lines) std::printf("%s\n", line.c_str());
        std::printf("\nTracing (MRays/s = W*H*%u / median frame ms; primary = W*H / median primary ms)\n", kAoSamples);
        std::printf("%-14s %-10s %-6s %11s %10s %10s %10s %7s %7s %7s\n", "scene", "gas", "AO", "frame ms", "MRays/s",
                    "prim ms", "prim MR/s", "hit %", "AO hit", "AO all");
        for (const TraceRow& r : rows) {
            const double px = double(r.width) * r.height;
            std::printf("%-14s %-10s %-6s %11.3f %10.1f %10.3f %10.1f %7.2f %7.4f %7.4f\n", r.scene.c_str(), r.gas.c_str(),
                        r.ao.c_str(), r.frame_ms, px * kAoSamples / r.frame_ms / 1e3, r.primary_ms, px / r.primary_ms / 1e3,
                        100 * r.stats.hit_fraction, r.stats.mean_ao_hit, r.stats.mean_ao);
        }
        if (!args.json.empty()) {
            write_file_atomically(args.json, json.str() + "\n");
            std::printf("wrote %s\n", args.json.c_str());
        }
        CUDA_CHECK(cudaStreamDestroy(stream));
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "optix_bench: %s\n", e.what());
        return 1;
    }
}
