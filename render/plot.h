// The feature plot of a dance (like the paper's Fig. 7 and 8), readable alone: a title with the
// song and the library; top, the music beat feature (ASC_beat, red bars) against the motion
// keyframe feature (MC_stop, blue), with the downbeats marked; bottom, Eq. 12's two sides on its
// shared scale (the song's energy target from ASC_intensity, red; MC_intensity, blue); time axes in
// seconds, value axes, a legend, and the report's quality figures. PNG (any raster format
// OpenImageIO writes, by extension), text drawn with DejaVu Sans, or SVG (.svg) for papers.
#pragma once
#include <string>
#include <vector>

namespace dg {

struct FeaturePlot {
  std::string title;                              // e.g. "pop.00001.wav danced with cmu_05_dance_cc (15 clips)"
  double fps = 30;                                // of the curves below
  std::vector<float> asc_beat, mc_stop;           // top panel
  std::vector<float> asc_intensity, mc_intensity; // bottom panel, on one scale
  std::vector<double> downbeats_s;
  std::vector<std::string> figures;               // quality figures, a line each, shown beside the panels
};

// Throws dg::Error(Output) naming the file; a partial file never lands at `path`.
void write_feature_plot(const std::string& path, const FeaturePlot& plot);

// Writes an 8-bit RGB image (PNG, JPEG... by extension) atomically. Throws dg::Error(Output).
void write_image(const std::string& path, int width, int height, const unsigned char* rgb);

}  // namespace dg
