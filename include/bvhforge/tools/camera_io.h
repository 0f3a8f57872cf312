// bvhforge tools: cameras from and to MeshLab ViewState files (the course's camera format).
#pragma once

#include <string>
#include <string_view>

#include "bvhforge/camera.h"

namespace bvhforge {

/// Reads a MeshLab camera (<VCGCamera .../> with FocalMm, PixelSizeMm, CenterPx, ViewportPx,
/// TranslationVector, RotationMatrix). Throws Error naming the file and attribute on bad input.
Camera load_meshlab_camera(const std::string& path);

/// The same from the file's text; `path` only names the source in messages.
Camera parse_meshlab_camera(std::string_view text, const std::string& path);

/// Writes a camera back as a MeshLab ViewState file (round-trips through load_meshlab_camera).
void save_meshlab_camera(const Camera& camera, const std::string& path);

}  // namespace bvhforge
