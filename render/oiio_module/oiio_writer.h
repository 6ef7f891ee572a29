// The C interface of the OpenImageIO writer module (libdancegraph_oiio.so), resolved with dlsym.
#pragma once
#include <cstddef>

extern "C" {
// Writes 8-bit RGB to tmp in the format that path's extension names. Returns 1 on success, else 0
// with a message in error.
int dg_oiio_write_rgb8(const char* path, const char* tmp, int width, int height, const unsigned char* rgb,
                       char* error, size_t error_size);
using DgOiioWriteRgb8 = decltype(&dg_oiio_write_rgb8);

// Draws UTF-8 text onto an 8-bit RGB image in place with the TrueType font at font_path, size in
// pixels, colour 0-255. (x, y) is the baseline's left end, centre or right end (align_x 0, 1, 2).
// Returns 1 on success, else 0 with a message in error.
int dg_oiio_draw_text(unsigned char* rgb, int width, int height, int x, int y, const char* text, int size,
                      const unsigned char* color, int align_x, const char* font_path, char* error, size_t error_size);
using DgOiioDrawText = decltype(&dg_oiio_draw_text);
}
