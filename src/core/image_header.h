// The pixel size an image file declares, read from its header without
// decoding it, and the largest image mimic decodes. OpenCV's decoders
// allocate the whole image from the header before reading any pixel, up to
// OpenCV's own ceiling of 2^30 pixels (OPENCV_IO_MAX_IMAGE_PIXELS, read once
// when the library loads): a 30 MB PNG of 30000 x 30000 zeros took 2.7 GB.
// Internal to the library.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

namespace mimic {

// A side of a camera, a frame or any image mimic reads: no camera makes more
// (8K is 7680 x 4320).
constexpr int kMaxImageSide = 16384;
// Pixels in all: 16384 x 8192 (8K is 33,177,600; a 150-megapixel sensor
// is refused).
constexpr long long kMaxImagePixels = 1LL << 27;

struct ImageHeader {
  const char* format = "";  // "PNG", "JPEG", ...
  long long width = 0, height = 0;
};

// The header of the image in DATA (its first SIZE bytes; the whole file for a
// JPEG, whose size may follow long metadata): PNG, JPEG, BMP, PNM (PBM, PGM,
// PPM, PAM, PFM), TIFF, WebP, Radiance HDR, Sun raster or JPEG 2000. nullopt
// for another format or a header cut short, which the decoder then judges.
std::optional<ImageHeader> ReadImageHeader(const unsigned char* data, size_t size);

// "" when WIDTH x HEIGHT is within the limits above; otherwise why not, e.g.
// "30000 x 30000 pixels, more than 16384 on a side".
std::string CheckImageSize(long long width, long long height);

// ReadImageHeader and CheckImageSize on DATA: "" when the image may be
// decoded (a format it does not know too), else why not, naming the format:
// "a PNG of 30000 x 30000 pixels, more than 16384 on a side".
std::string CheckImageHeader(const unsigned char* data, size_t size);

}  // namespace mimic
