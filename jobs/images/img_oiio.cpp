// The OpenImageIO shim: the only C++ file, and the only one that sees OIIO headers.
// Every exported function catches every exception (Embree's RTC_CATCH pattern). Built as
// a loadable module (see img_module.h), so it links nothing of bvhopt: errors are written
// into the caller's bo_error here, first error wins as everywhere else.
#include "img_module.h"

#include <OpenImageIO/imageio.h>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

using OIIO::ImageInput;
using OIIO::ImageOutput;
using OIIO::ImageSpec;
using OIIO::TypeDesc;

namespace {

bo_status fail(bo_error *err, bo_status st, const char *op, const char *path,
               const std::string &why) {
    if (err && err->status == BO_OK) {
        err->status = st;
        std::snprintf(err->message, sizeof err->message, "%s %s: %s", op, path,
                      why.empty() ? "unknown error" : why.c_str());
    }
    return st;
}

bo_status write_image(const char *path, const void *pixels, TypeDesc src, uint32_t w, uint32_t h,
                      const ImageSpec &spec, bo_error *err) {
    auto out = ImageOutput::create(path);
    if (!out) {
        return fail(err, BO_ERR_IO, "cannot create", path, OIIO::geterror());
    }
    if (!out->open(path, spec)) {
        return fail(err, BO_ERR_IO, "cannot open for writing", path, out->geterror());
    }
    OIIO::stride_t xs = (OIIO::stride_t)(3 * src.size());
    if (!out->write_image(src, pixels, xs, xs * (OIIO::stride_t)w)) {
        std::string e = out->geterror();
        out->close();
        return fail(err, BO_ERR_IO, "cannot write", path, e);
    }
    if (!out->close()) {
        return fail(err, BO_ERR_IO, "cannot close", path, out->geterror());
    }
    (void)h;
    return BO_OK;
}

float srgb_encode(float v) {
    if (!(v > 0.0f)) {
        return 0.0f;
    }
    if (v >= 1.0f) {
        return 1.0f;
    }
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

/* The 8-bit sRGB code of a linear value, lround(255 * srgb_encode(v)), by a table: one
 * pow per pixel channel was most of the PNG write (2.4 million of them at 1024 x 768).
 * The floats in [0, 1) fall in buckets by their top 16 bits; a bucket is narrower than
 * the step between two codes (v / 128 against 1 / (255 srgb'(v)) for every v < 1), so it
 * holds at most one code change: its code at the start, and the first float of the next
 * code. Those are found once, by bisection over the ordered bit patterns of the
 * non-negative floats with the same formula, so every code is the formula's own. */
class SrgbCodes {
  public:
    SrgbCodes() {
        float first[256]; /* first[k]: the smallest float whose code is >= k */
        first[0] = 0.0f;
        for (int k = 1; k < 256; ++k) {
            uint32_t lo = 0, hi = ONE; /* code(1) = 255 >= k */
            while (lo < hi) {
                uint32_t mid = lo + (hi - lo) / 2;
                if (code_of(from_bits(mid)) >= k) {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            first[k] = from_bits(lo);
        }
        int k = 0;
        for (uint32_t b = 0; b < N_BUCKETS; ++b) {
            float start = from_bits(b << SHIFT);
            while (k < 255 && first[k + 1] <= start) {
                ++k;
            }
            base_[b] = (unsigned char)k;
            next_[b] = k < 255 ? first[k + 1] : 2.0f; /* 2: beyond every value in [0, 1) */
        }
    }
    unsigned char code(float v) const {
        if (!(v > 0.0f)) {
            return 0; /* also NaN, as srgb_encode */
        }
        if (v >= 1.0f) {
            return 255;
        }
        uint32_t b = to_bits(v) >> SHIFT;
        return (unsigned char)(base_[b] + (v >= next_[b] ? 1 : 0));
    }

  private:
    static constexpr uint32_t ONE = 0x3f800000u; /* the bits of 1.0f */
    static constexpr int SHIFT = 16;
    static constexpr uint32_t N_BUCKETS = ONE >> SHIFT;
    static int code_of(float v) { return (int)std::lround(255.0f * srgb_encode(v)); }
    static float from_bits(uint32_t b) {
        float f;
        std::memcpy(&f, &b, sizeof f);
        return f;
    }
    static uint32_t to_bits(float f) {
        uint32_t b;
        std::memcpy(&b, &f, sizeof b);
        return b;
    }
    unsigned char base_[N_BUCKETS];
    float next_[N_BUCKETS];
};

} // namespace

extern "C" bo_status img_module_write_exr(const char *path, const float *rgb, uint32_t width,
                                   uint32_t height, bo_error *err) {
    try {
        ImageSpec spec((int)width, (int)height, 3, TypeDesc::HALF);
        spec.attribute("compression", "zip");
        /* No write time in the file: the same image gives the same bytes (artifacts are
         * compared by their SHA-256), whenever it was written. */
        spec.attribute("DateTime", "");
        return write_image(path, rgb, TypeDesc::FLOAT, width, height, spec, err);
    } catch (const std::bad_alloc &) {
        return fail(err, BO_ERR_NOMEM, "out of memory writing", path, "");
    } catch (const std::exception &e) {
        return fail(err, BO_ERR_IO, "cannot write", path, e.what());
    } catch (...) {
        return fail(err, BO_ERR_IO, "cannot write", path, "unknown exception");
    }
}

extern "C" bo_status img_module_write_png(const char *path, const float *rgb, uint32_t width,
                                   uint32_t height, bo_error *err) {
    unsigned char *px = nullptr;
    try {
        size_t n = (size_t)width * height * 3;
        px = static_cast<unsigned char *>(std::malloc(n > 0 ? n : 1));
        if (px == nullptr) {
            return fail(err, BO_ERR_NOMEM, "out of memory writing", path, "");
        }
        static const SrgbCodes codes; /* thread-safe initialization (C++11) */
        for (size_t i = 0; i < n; ++i) {
            px[i] = codes.code(rgb[i]);
        }
        ImageSpec spec((int)width, (int)height, 3, TypeDesc::UINT8);
        spec.attribute("oiio:ColorSpace", "sRGB");
        /* A preview: zlib's fastest level, a third of the default level's time for a
         * file about a tenth larger. */
        spec.attribute("png:compressionLevel", 1);
        bo_status st = write_image(path, px, TypeDesc::UINT8, width, height, spec, err);
        std::free(px);
        return st;
    } catch (const std::bad_alloc &) {
        std::free(px);
        return fail(err, BO_ERR_NOMEM, "out of memory writing", path, "");
    } catch (const std::exception &e) {
        std::free(px);
        return fail(err, BO_ERR_IO, "cannot write", path, e.what());
    } catch (...) {
        std::free(px);
        return fail(err, BO_ERR_IO, "cannot write", path, "unknown exception");
    }
}

extern "C" bo_status img_module_read(const char *path, float **pixels, uint32_t *width, uint32_t *height,
                              uint32_t *channels, bo_error *err) {
    *pixels = nullptr;
    float *buf = nullptr;
    try {
        auto in = ImageInput::open(path);
        if (!in) {
            return fail(err, BO_ERR_IO, "cannot open", path, OIIO::geterror());
        }
        const ImageSpec &spec = in->spec();
        if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
            return fail(err, BO_ERR_IO, "cannot read", path, "empty image");
        }
        size_t n = (size_t)spec.width * (size_t)spec.height * (size_t)spec.nchannels;
        buf = static_cast<float *>(std::malloc(n * sizeof(float)));
        if (buf == nullptr) {
            return fail(err, BO_ERR_NOMEM, "out of memory reading", path, "");
        }
        if (!in->read_image(0, 0, 0, spec.nchannels, TypeDesc::FLOAT, buf)) {
            std::string e = in->geterror();
            std::free(buf);
            buf = nullptr;
            return fail(err, BO_ERR_IO, "cannot read", path, e);
        }
        in->close();
        *width = (uint32_t)spec.width;
        *height = (uint32_t)spec.height;
        *channels = (uint32_t)spec.nchannels;
        *pixels = buf;
        return BO_OK;
    } catch (const std::bad_alloc &) {
        std::free(buf);
        return fail(err, BO_ERR_NOMEM, "out of memory reading", path, "");
    } catch (const std::exception &e) {
        std::free(buf);
        return fail(err, BO_ERR_IO, "cannot read", path, e.what());
    } catch (...) {
        std::free(buf);
        return fail(err, BO_ERR_IO, "cannot read", path, "unknown exception");
    }
}

extern "C" void img_module_free(float *pixels) {
    std::free(pixels);
}

extern "C" const char *img_module_version(void) {
    return "OpenImageIO " OIIO_VERSION_STRING;
}
