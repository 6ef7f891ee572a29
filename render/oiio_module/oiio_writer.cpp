// The only code that touches OpenImageIO, built as a module that write_image() loads on first use:
// Debian's OpenImageIO pulls in some 260 shared libraries (OpenCV, GDAL, DICOM...), and linking
// it into the program cost every command ~0.3 s of start-up, most of `dancegraph beats`' time.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <string>

#include "render/oiio_module/oiio_writer.h"

extern "C" int dg_oiio_write_rgb8(const char* path, const char* tmp, int width, int height, const unsigned char* rgb,
                                  char* error, size_t error_size) {
  auto fail = [&](const std::string& what) {
    std::snprintf(error, error_size, "%s", what.c_str());
    return 0;
  };
  try {
    // The writer is chosen by the target's extension; the data goes to the temporary.
    auto out = OIIO::ImageOutput::create(path);
    if (!out) return fail("no image writer for this file type");
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    if (!out->open(tmp, spec)) return fail("cannot write (" + out->geterror() + ")");
    const bool ok = out->write_image(OIIO::TypeDesc::UINT8, rgb);
    const bool closed = out->close();
    if (!ok || !closed) return fail("write failed (" + out->geterror() + ")");
    return 1;
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}

extern "C" int dg_oiio_draw_text(unsigned char* rgb, int width, int height, int x, int y, const char* text, int size,
                                 const unsigned char* color, int align_x, const char* font_path, char* error,
                                 size_t error_size) {
  try {
    // The ImageBuf wraps the caller's pixels, so the text is composited onto them directly.
    OIIO::ImageBuf buf(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::UINT8), rgb);
    const float c[3] = {color[0] / 255.0f, color[1] / 255.0f, color[2] / 255.0f};
    const auto align = align_x == 1 ? OIIO::ImageBufAlgo::TextAlignX::Center
                       : align_x == 2 ? OIIO::ImageBufAlgo::TextAlignX::Right
                                      : OIIO::ImageBufAlgo::TextAlignX::Left;
    if (OIIO::ImageBufAlgo::render_text(buf, x, y, text, size, font_path, c, align)) return 1;
    std::snprintf(error, error_size, "cannot draw text with the font %s (%s)", font_path, buf.geterror().c_str());
  } catch (const std::exception& e) {
    std::snprintf(error, error_size, "%s", e.what());
  }
  return 0;
}
