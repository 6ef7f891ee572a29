// The JSON report of a dance: the song's analysis, the segments, the features along the result,
// each step's scores, the quality figures, the graph, the parameters and the warnings.
#pragma once
#include <nlohmann/json.hpp>

#include "compute/backend.h"
#include "host/pipeline/dance_pipeline.h"
#include "host/synth/quality.h"

namespace dg {

// The segments of a choreography: runs of clip frames and transitions, in output order.
nlohmann::json segments_json(const MotionGraph& g, const Choreography& ch);

nlohmann::json dance_report(const DanceRequest& req, const DanceResult& res, const DanceQuality& q,
                            const compute::Backend& backend);

// `report` written to `path` as report.dump(1) and a newline, atomically (AtomicFile), its text
// streamed out as it is made: a three-hour dance's is about 50 MB, which dump() held whole, twice
// with the newline added. Throws dg::Error(Output) naming the path (a full disk).
void write_report(const std::string& path, const nlohmann::json& report);

}  // namespace dg
