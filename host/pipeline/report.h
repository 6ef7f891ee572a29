// The JSON report of a dance: the song's analysis, the segments, the features along the result,
// each step's scores, the quality figures, the graph, the parameters and the warnings.
#pragma once
#include <nlohmann/json.hpp>

#include "compute/backend.h"
#include "host/pipeline/dance_pipeline.h"
#include "host/synth/quality.h"
#include "host/util/json_stream.h"

namespace dg {

// The segments of a choreography: runs of clip frames and transitions, in output order.
nlohmann::json segments_json(const MotionGraph& g, const Choreography& ch);

// With `deferred`, the per-frame arrays (the features along the dance and the music's grid: ten
// arrays, 160 B a frame as JSON values, 50 MB for three hours) are null in the document, and made
// from `res` (which must outlive the writing) as write_report reaches each.
nlohmann::json dance_report(const DanceRequest& req, const DanceResult& res, const DanceQuality& q,
                            const compute::Backend& backend, DeferredArrays* deferred = nullptr);

// `report` written to `path` as report.dump(1) and a newline, atomically (AtomicFile), its text
// streamed out as it is made: a three-hour dance's is about 50 MB, which dump() held whole, twice
// with the newline added; the deferred arrays at their places, each made as it is reached. Throws
// dg::Error(Output) naming the path (a full disk).
void write_report(const std::string& path, const nlohmann::json& report, const DeferredArrays& deferred = {});

}  // namespace dg
