// Resolving a SCENE argument and its camera, shared by render and bench.
#pragma once

#include <cstdint>
#include <string>

#include "bvhforge/camera.h"
#include "bvhforge/tools/mesh_io.h"
#include "bvhforge/tools/scene.h"
#include "cli/args.h"

namespace bvhforge::cli {

/// A loaded scene and where its camera comes from.
struct LoadedScene {
    std::string name;            ///< workload name, file name or procedural spec
    Scene scene;
    std::string workload_camera; ///< absolute path of the workload's camera file, or ""
    double load_ms = 0;
};

/// The shared data folder: --shared DIR, else $BVHF_SHARED_DIR, else ../shared next to the
/// source checkout.
std::string shared_dir_from(Args& args);

/// --max-decompressed SIZE: the most a gzip mesh file may inflate to (default 4G).
LoadOptions load_options_from(Args& args);

/// "4G", "512M", "64K", "1.5G" (binary units; an optional trailing "B" or "iB") or plain bytes;
/// throws UsageError naming `option` otherwise.
uint64_t parse_byte_size(const std::string& text, const std::string& option);

/// Loads SCENE: a standard workload name (sponza, dragon9, ...), a procedural spec or a mesh file
/// (files with `load`).
LoadedScene load_scene_arg(const std::string& spec, const std::string& shared_dir, const LoadOptions& load);

/// Camera options every command that traces accepts.
struct CameraOptions {
    std::string camera_file;  ///< --camera
    std::string look_at;      ///< --look-at ex,ey,ez,tx,ty,tz[,ux,uy,uz]
    float fov = 45.0f;        ///< --fov (vertical, degrees) for look-at and automatic cameras
    std::string up = "y";     ///< --up x|y|z for the automatic camera
    uint32_t width = 0, height = 0;  ///< --width/--height; 0 = the camera file's or 1920x1080
};
CameraOptions camera_options_from(Args& args);

/// The camera: --camera, else --look-at, else the workload's camera, else the scene's suggested
/// view, else automatic framing of the bounds. `source` says which.
Camera choose_camera(const CameraOptions& options, const LoadedScene& scene, std::string& source);

}  // namespace bvhforge::cli
