// bvhforge tools: the frame's images (PNG for looking, .npy for numbers) and overlap pairs as .npy.
#pragma once

#include <cstdint>
#include <string>

#include "bvhforge/overlap.h"
#include "bvhforge/render.h"

namespace bvhforge {

/// Writes face_ids.png (a random colour per id, fixed seed; background one fixed colour).
void write_face_id_png(const Frame& frame, const std::string& path);
/// Writes ao.png (greyscale, 0 = fully occluded).
void write_ao_png(const Frame& frame, const std::string& path);
/// Writes face_ids.npy (int32, shape (H, W)) and ao.npy (float32, shape (H, W)).
void write_face_id_npy(const Frame& frame, const std::string& path);
void write_ao_npy(const Frame& frame, const std::string& path);

/// The colour face id `id` gets in face_ids.png (RGB), exposed for tests and other tools.
void face_id_colour(int32_t id, uint8_t rgb[3]);

/// Writes the pairs as a NumPy .npy array of uint32, shape (pairs, 2).
void write_pairs_npy(const OverlapResult& result, const std::string& path);

/// The bytes of those files, for writing several as one step (write_files_atomically in
/// bvhforge/tools/output_files.h). Every write_* above writes atomically (WriteError on failure).
std::string face_id_png_bytes(const Frame& frame);
std::string ao_png_bytes(const Frame& frame);
std::string face_id_npy_bytes(const Frame& frame);
std::string ao_npy_bytes(const Frame& frame);
std::string pairs_npy_bytes(const OverlapResult& result);

}  // namespace bvhforge
