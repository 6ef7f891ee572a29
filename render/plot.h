// The feature plot of a dance (like the paper's Fig. 7 and 8): top, the music beat feature
// (ASC_beat, red bars) against the motion keyframe feature (MC_stop, blue); bottom, the two
// intensities (ASC_intensity red, MC_intensity blue), both as z-scores. Written as PNG.
#pragma once
#include <string>
#include <vector>

namespace dg {

void write_feature_plot(const std::string& path, double fps, const std::vector<float>& asc_beat,
                        const std::vector<float>& mc_stop, const std::vector<float>& asc_intensity,
                        const std::vector<float>& mc_intensity);

// Writes an 8-bit RGB image (PNG, JPEG... by extension) atomically. Throws dg::Error(Output).
void write_image(const std::string& path, int width, int height, const unsigned char* rgb);

}  // namespace dg
