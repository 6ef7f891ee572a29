// dance_song SONG MOTION OUT_PREFIX: dances SONG with the BVH clips of MOTION (a folder, a file or
// a .dgraph) through dancegraph's public API, writing OUT_PREFIX.bvh, .glb and .png, and prints
// what it measured. Exit codes as the dancegraph command's.
#include <dancegraph/dancegraph.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: dance_song SONG MOTION OUT_PREFIX\n");
    return 2;
  }
  const std::string prefix = argv[3];
  dancegraph::DanceOptions options;
  options.bvh = prefix + ".bvh";
  options.gltf = prefix + ".glb";
  options.plot = prefix + ".png";
  options.backend = "cpu";
  try {
    const dancegraph::BeatAnalysis beats = dancegraph::analyze_beats(argv[1], "cpu");
    const dancegraph::DanceSummary d = dancegraph::dance(argv[1], argv[2], options);
    std::printf("dancegraph %s: %.1f s at %.1f BPM (%zu beats, metre %d); %lld frames at %.0f fps\n",
                dancegraph::version(), d.duration_s, d.tempo_bpm, beats.beats_s.size(), d.meter,
                static_cast<long long>(d.frames), d.fps);
    std::printf("energy %.2f h/s, still %.2f, repeats %.2f, beat alignment %.2f\n", d.energy, d.still_fraction,
                d.repeat_fraction, d.beat_alignment);
  } catch (const dancegraph::Error& e) {
    std::fprintf(stderr, "dance_song: %s\n", e.what());
    return e.exit_code();
  }
  return 0;
}
