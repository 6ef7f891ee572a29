// The C interface of the OpenImageIO writer module (libdancegraph_oiio.so), resolved with dlsym.
#pragma once
#include <cstddef>

extern "C" {
// Writes 8-bit RGB to tmp in the format that path's extension names. Returns 1 on success, else 0
// with a message in error.
int dg_oiio_write_rgb8(const char* path, const char* tmp, int width, int height, const unsigned char* rgb,
                       char* error, size_t error_size);
using DgOiioWriteRgb8 = decltype(&dg_oiio_write_rgb8);
}
