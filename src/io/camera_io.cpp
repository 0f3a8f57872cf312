// MeshLab ViewState camera files.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bvhforge/tools/camera_io.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/output_files.h"
#include "core/math/vec.h"

namespace bvhforge {
namespace {

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(located(path, 0, "cannot open camera file"));
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// The numbers of attribute `name` inside the tag text, exactly `count` of them.
std::vector<double> attribute_numbers(const std::string& path, const std::string& tag, const std::string& name,
                                      size_t count) {
    size_t pos = 0;
    for (;;) {
        pos = tag.find(name, pos);
        if (pos == std::string::npos) throw Error(located(path, 0, "VCGCamera has no attribute " + name));
        const bool starts = pos == 0 || std::isspace(static_cast<unsigned char>(tag[pos - 1]));
        size_t eq = pos + name.size();
        while (eq < tag.size() && std::isspace(static_cast<unsigned char>(tag[eq]))) ++eq;
        if (starts && eq < tag.size() && tag[eq] == '=') {
            pos = eq + 1;
            break;
        }
        pos += name.size();
    }
    while (pos < tag.size() && std::isspace(static_cast<unsigned char>(tag[pos]))) ++pos;
    if (pos >= tag.size() || (tag[pos] != '"' && tag[pos] != '\'')) {
        throw Error(located(path, 0, "attribute " + name + " is not quoted"));
    }
    const char quote = tag[pos];
    const size_t end = tag.find(quote, pos + 1);
    if (end == std::string::npos) throw Error(located(path, 0, "attribute " + name + " is not terminated"));
    std::istringstream values(tag.substr(pos + 1, end - pos - 1));
    std::vector<double> out;
    std::string token;
    while (values >> token) {
        char* stop = nullptr;
        const double v = std::strtod(token.c_str(), &stop);
        if (stop == token.c_str() || *stop != '\0' || !std::isfinite(v)) {
            throw Error(located(path, 0, "attribute " + name + ": '" + token + "' is not a finite number"));
        }
        out.push_back(v);
    }
    if (out.size() < count) {
        throw Error(located(path, 0, "attribute " + name + " has " + std::to_string(out.size()) +
                                         " numbers, expected " + std::to_string(count)));
    }
    out.resize(count);
    return out;
}

}  // namespace

Camera load_meshlab_camera(const std::string& path) { return parse_meshlab_camera(read_text(path), path); }

Camera parse_meshlab_camera(std::string_view text, const std::string& path) {
    const size_t start = text.find("<VCGCamera");
    if (start == std::string::npos) throw Error(located(path, 0, "no <VCGCamera> element (not a MeshLab camera file)"));
    const size_t end = text.find('>', start);
    if (end == std::string::npos) throw Error(located(path, 0, "<VCGCamera> element is not closed"));
    const std::string tag(text.substr(start + 10, end - start - 10));

    const double focal = attribute_numbers(path, tag, "FocalMm", 1)[0];
    const std::vector<double> pixel = attribute_numbers(path, tag, "PixelSizeMm", 2);
    const std::vector<double> centre_px = attribute_numbers(path, tag, "CenterPx", 2);
    const std::vector<double> viewport = attribute_numbers(path, tag, "ViewportPx", 2);
    const std::vector<double> translation = attribute_numbers(path, tag, "TranslationVector", 3);
    const std::vector<double> rotation = attribute_numbers(path, tag, "RotationMatrix", 16);

    if (!(focal > 0) || !(pixel[0] > 0) || !(pixel[1] > 0)) {
        throw Error(located(path, 0, "FocalMm and PixelSizeMm must be positive"));
    }
    for (double v : viewport) {
        if (!(v >= 1 && v <= 1 << 20) || v != std::floor(v)) {
            throw Error(located(path, 0, "ViewportPx must hold two positive integers up to 2^20"));
        }
    }
    Camera cam;
    cam.width = static_cast<uint32_t>(viewport[0]);
    cam.height = static_cast<uint32_t>(viewport[1]);
    cam.fx = static_cast<float>(focal / pixel[0]);
    cam.fy = static_cast<float>(focal / pixel[1]);
    cam.cx = static_cast<float>(centre_px[0]);
    cam.cy = static_cast<float>(centre_px[1]);
    cam.centre = Vec3{float(-translation[0]), float(-translation[1]), float(-translation[2])};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) cam.rot[3 * r + c] = static_cast<float>(rotation[4 * r + c]);
    }
    // Every value must survive the rounding to float (1e300 would become infinity), then the
    // camera the checks every renderer makes (an orthonormal rotation, a centre in range, ...).
    const auto fits_float = [](double v) { return std::fabs(v) <= 3.4028234663852886e38; };
    const std::pair<const char*, const std::vector<double>*> all[] = {
        {"PixelSizeMm", &pixel}, {"CenterPx", &centre_px}, {"TranslationVector", &translation}, {"RotationMatrix", &rotation}};
    for (const auto& [name, values] : all) {
        for (double v : *values) {
            if (!fits_float(v)) {
                throw Error(located(path, 0, std::string("attribute ") + name + ": " + std::to_string(v) +
                                                 " is beyond float32's range"));
            }
        }
    }
    if (!fits_float(focal / pixel[0]) || !fits_float(focal / pixel[1])) {
        throw Error(located(path, 0, "FocalMm / PixelSizeMm is beyond float32's range"));
    }
    try {
        check_camera(cam);
    } catch (const Error& e) {
        throw Error(located(path, 0, e.what()));
    }
    return cam;
}

void save_meshlab_camera(const Camera& cam, const std::string& path) {
    const double pixel = 0.0369161;  // MeshLab's default pixel size in mm
    const double focal = double(cam.fx) * pixel;
    const double pixel_y = focal / double(cam.fy);
    char buf[1024];
    std::string text = "<!DOCTYPE ViewState>\n<project>\n <VCGCamera BinaryData=\"0\" FocalMm=\"";
    std::snprintf(buf, sizeof buf, "%.17g\" RotationMatrix=\"", focal);
    text += buf;
    for (int r = 0; r < 3; ++r) {
        std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g 0 ", cam.rot[3 * r], cam.rot[3 * r + 1], cam.rot[3 * r + 2]);
        text += buf;
    }
    std::snprintf(buf, sizeof buf,
                  "0 0 0 1 \" TranslationVector=\"%.17g %.17g %.17g 1\" LensDistortion=\"0 0\" "
                  "PixelSizeMm=\"%.17g %.17g\" ViewportPx=\"%u %u\" CenterPx=\"%.17g %.17g\" CameraType=\"0\"/>\n",
                  -double(cam.centre.x), -double(cam.centre.y), -double(cam.centre.z), pixel, pixel_y, cam.width,
                  cam.height, double(cam.cx), double(cam.cy));
    text += buf;
    text += " <ViewSettings TrackScale=\"1\" FarPlane=\"100\" NearPlane=\"0.1\"/>\n</project>\n";
    write_file_atomically(path, text);
}

}  // namespace bvhforge
