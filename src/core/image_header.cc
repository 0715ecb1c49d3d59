#include "core/image_header.h"

#include <cctype>
#include <cstdint>
#include <cstring>

namespace mimic {
namespace {

uint32_t Big(const unsigned char* p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

uint32_t Little(const unsigned char* p, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

bool Starts(const unsigned char* data, size_t size, const char* magic, size_t length) {
  return size >= length && std::memcmp(data, magic, length) == 0;
}

// JPEG: the first start-of-frame marker's height and width, walking the
// marker segments as libjpeg does.
std::optional<ImageHeader> Jpeg(const unsigned char* d, size_t size) {
  size_t i = 2;
  while (i + 4 <= size) {
    if (d[i] != 0xFF) return std::nullopt;
    const unsigned char marker = d[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length
      i += 2;
      continue;
    }
    const size_t length = Big(d + i + 2, 2);
    const bool frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      if (i + 9 > size) return std::nullopt;
      return ImageHeader{"JPEG", Big(d + i + 7, 2), Big(d + i + 5, 2)};
    }
    if (marker == 0xD9 || marker == 0xDA || length < 2) return std::nullopt;
    i += 2 + length;
  }
  return std::nullopt;
}

// Netpbm (P1-P7, PF, Pf): ASCII fields after the magic, '#' comments between.
std::optional<ImageHeader> Pnm(const unsigned char* d, size_t size) {
  size_t i = 2;
  auto number = [&](long long* value) {
    while (i < size) {
      if (d[i] == '#') {
        while (i < size && d[i] != '\n' && d[i] != '\r') ++i;
      } else if (std::isspace(d[i])) {
        ++i;
      } else {
        break;
      }
    }
    if (i >= size || !std::isdigit(d[i])) return false;
    *value = 0;
    while (i < size && std::isdigit(d[i])) {
      if (*value > 1000000000) return false;
      *value = *value * 10 + (d[i++] - '0');
    }
    return true;
  };
  ImageHeader header{d[1] == 'F' || d[1] == 'f' ? "PFM" : "PNM", 0, 0};
  if (d[1] == '7') {  // PAM: "WIDTH w" and "HEIGHT h" lines before ENDHDR
    header.format = "PAM";
    const std::string text(reinterpret_cast<const char*>(d), size < 4096 ? size : 4096);
    for (const char* key : {"\nWIDTH", "\nHEIGHT"}) {
      const size_t at = text.find(key);
      if (at == std::string::npos) return std::nullopt;
      i = at + std::strlen(key);
      if (!number(key[1] == 'W' ? &header.width : &header.height)) return std::nullopt;
    }
    return header;
  }
  if (!number(&header.width) || !number(&header.height)) return std::nullopt;
  return header;
}

// TIFF: ImageWidth (256) and ImageLength (257) in the first directory.
std::optional<ImageHeader> Tiff(const unsigned char* d, size_t size) {
  const bool little = d[0] == 'I';
  auto read = [&](size_t at, int bytes) {
    return little ? Little(d + at, bytes) : Big(d + at, bytes);
  };
  const size_t directory = read(4, 4);
  if (directory + 2 > size) return std::nullopt;
  const size_t entries = read(directory, 2);
  ImageHeader header{"TIFF", -1, -1};
  for (size_t k = 0; k < entries; ++k) {
    const size_t at = directory + 2 + 12 * k;
    if (at + 12 > size) return std::nullopt;
    const uint32_t tag = read(at, 2), type = read(at + 2, 2);
    if (tag != 256 && tag != 257) continue;
    const long long value = type == 3 ? read(at + 8, 2) : type == 4 ? read(at + 8, 4) : -1;
    (tag == 256 ? header.width : header.height) = value;
  }
  if (header.width < 0 || header.height < 0) return std::nullopt;
  return header;
}

// WebP: the VP8X canvas, or the VP8L or VP8 bitstream's own size.
std::optional<ImageHeader> WebP(const unsigned char* d, size_t size) {
  if (size < 30) return std::nullopt;
  if (std::memcmp(d + 12, "VP8X", 4) == 0) {
    return ImageHeader{"WebP", Little(d + 24, 3) + 1LL, Little(d + 27, 3) + 1LL};
  }
  if (std::memcmp(d + 12, "VP8L", 4) == 0) {
    const uint32_t bits = Little(d + 21, 4);
    return ImageHeader{"WebP", (bits & 0x3FFF) + 1LL, ((bits >> 14) & 0x3FFF) + 1LL};
  }
  if (std::memcmp(d + 12, "VP8 ", 4) == 0) {
    return ImageHeader{"WebP", Little(d + 26, 2) & 0x3FFF, Little(d + 28, 2) & 0x3FFF};
  }
  return std::nullopt;
}

// Radiance HDR: header lines up to a blank one, then "-Y H +X W" (any signs
// and order of the two axes).
std::optional<ImageHeader> Radiance(const unsigned char* d, size_t size) {
  const std::string text(reinterpret_cast<const char*>(d), size < 65536 ? size : 65536);
  const size_t blank = text.find("\n\n");
  if (blank == std::string::npos) return std::nullopt;
  long long a = 0, b = 0;
  char first = 0, second = 0;
  if (std::sscanf(text.c_str() + blank + 2, "%*[-+]%c %lld %*[-+]%c %lld", &first, &a, &second,
                  &b) != 4) {
    return std::nullopt;
  }
  return first == 'Y' ? ImageHeader{"Radiance HDR", b, a} : ImageHeader{"Radiance HDR", a, b};
}

// JPEG 2000: a codestream's SIZ marker, or a JP2 file's ihdr box.
std::optional<ImageHeader> Jpeg2000(const unsigned char* d, size_t size, bool codestream) {
  if (codestream) {
    if (size < 24) return std::nullopt;
    // Xsiz, Ysiz, then the image's offset XOsiz, YOsiz.
    return ImageHeader{"JPEG 2000", static_cast<long long>(Big(d + 8, 4)) - Big(d + 16, 4),
                       static_cast<long long>(Big(d + 12, 4)) - Big(d + 20, 4)};
  }
  const unsigned char* ihdr =
      static_cast<const unsigned char*>(memmem(d, size < 4096 ? size : 4096, "ihdr", 4));
  if (ihdr == nullptr || ihdr + 12 > d + size) return std::nullopt;
  return ImageHeader{"JPEG 2000", Big(ihdr + 8, 4), Big(ihdr + 4, 4)};
}

}  // namespace

std::optional<ImageHeader> ReadImageHeader(const unsigned char* d, size_t size) {
  if (Starts(d, size, "\x89PNG\r\n\x1a\n", 8)) {
    if (size < 24 || std::memcmp(d + 12, "IHDR", 4) != 0) return std::nullopt;
    return ImageHeader{"PNG", Big(d + 16, 4), Big(d + 20, 4)};
  }
  if (Starts(d, size, "\xFF\xD8", 2)) return Jpeg(d, size);
  if (Starts(d, size, "BM", 2)) {
    if (size < 26) return std::nullopt;
    if (Little(d + 14, 4) == 12) return ImageHeader{"BMP", Little(d + 18, 2), Little(d + 20, 2)};
    // Signed: a negative height is a top-down image.
    const int32_t width = static_cast<int32_t>(Little(d + 18, 4));
    const int32_t height = static_cast<int32_t>(Little(d + 22, 4));
    return ImageHeader{"BMP", width < 0 ? -static_cast<long long>(width) : width,
                       height < 0 ? -static_cast<long long>(height) : height};
  }
  if (size >= 3 && d[0] == 'P' && ((d[1] >= '1' && d[1] <= '7') || d[1] == 'F' || d[1] == 'f') &&
      std::isspace(d[2])) {
    return Pnm(d, size);
  }
  if (Starts(d, size, "II*\0", 4) || Starts(d, size, "MM\0*", 4)) {
    if (size < 8) return std::nullopt;
    return Tiff(d, size);
  }
  if (Starts(d, size, "RIFF", 4) && size >= 12 && std::memcmp(d + 8, "WEBP", 4) == 0) {
    return WebP(d, size);
  }
  if (Starts(d, size, "#?RADIANCE", 10) || Starts(d, size, "#?RGBE", 6)) return Radiance(d, size);
  if (Starts(d, size, "\x59\xA6\x6A\x95", 4)) {
    if (size < 12) return std::nullopt;
    return ImageHeader{"Sun raster", Big(d + 4, 4), Big(d + 8, 4)};
  }
  if (Starts(d, size, "\xFF\x4F\xFF\x51", 4)) return Jpeg2000(d, size, true);
  if (Starts(d, size, "\x00\x00\x00\x0CjP  \r\n\x87\n", 12)) return Jpeg2000(d, size, false);
  return std::nullopt;
}

std::string CheckImageSize(long long width, long long height) {
  const std::string size = std::to_string(width) + " x " + std::to_string(height) + " pixels";
  if (width > kMaxImageSide || height > kMaxImageSide) {
    return size + ", more than " + std::to_string(kMaxImageSide) + " on a side";
  }
  if (width * height > kMaxImagePixels) {
    return size + ", more than " + std::to_string(kMaxImagePixels) + " in all";
  }
  return "";
}

std::string CheckImageHeader(const unsigned char* data, size_t size) {
  const std::optional<ImageHeader> header = ReadImageHeader(data, size);
  if (!header) return "";
  const std::string why = CheckImageSize(header->width, header->height);
  return why.empty() ? why : std::string("a ") + header->format + " of " + why;
}

}  // namespace mimic
