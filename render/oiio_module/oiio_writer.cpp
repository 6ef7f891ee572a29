// The only code that touches OpenImageIO, built as a module that write_image() loads on first use:
// Debian's OpenImageIO pulls in some 260 shared libraries (OpenCV, GDAL, DICOM...), and linking
// it into the program cost every command ~0.3 s of start-up, most of `dancegraph beats`' time.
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
