#include "core/work.hpp"

#include <cmath>

namespace cumulus {

const char* toString(WorkKind kind) {
  switch (kind) {
    case WorkKind::Frame: return "frame";
    case WorkKind::Panorama: return "panorama";
    case WorkKind::Cubemap: return "cubemap";
    case WorkKind::Sequence: return "sequence";
  }
  return "?";
}

Result<WorkKind> parseWorkKind(const std::string& name) {
  for (WorkKind k : {WorkKind::Frame, WorkKind::Panorama, WorkKind::Cubemap, WorkKind::Sequence})
    if (name == toString(k)) return k;
  return makeError(ErrorKind::InvalidArgument, "kind must be one of \"frame\", \"panorama\", \"cubemap\", \"sequence\"");
}

RenderRequest WorkPlan::frame(int i) const {
  RenderRequest r = base;
  r.clouds.time_s = base.clouds.time_s + i * timeStep_s;
  return r;
}

Result<WorkPlan> planWork(WorkKind kind, const RenderRequest& request, int frames, double timeStep_s) {
  if (kind != WorkKind::Sequence && frames != 1)
    return makeError(ErrorKind::InvalidArgument, std::string("frames: only a sequence has more than one frame, not a ") +
                                                     toString(kind));
  RenderRequest base = request;
  if (kind == WorkKind::Panorama || kind == WorkKind::Cubemap) {
    // A request that asks for the other environment map contradicts the kind (as the jobs API
    // rules); a perspective one (the default) is turned into the kind's.
    const char* forced = kind == WorkKind::Panorama ? "equirect" : "cubemap";
    if (request.camera.kind != "perspective" && request.camera.kind != forced)
      return makeError(ErrorKind::InvalidArgument, std::string("camera.kind must be \"") + forced +
                                                       "\" (or left out) for a " + toString(kind));
    // Through the parser, so the environment map's size rules and errors are the request's own.
    nlohmann::json body = canonicalJson(request);
    body["camera"]["kind"] = forced;
    body["output"].erase("height");
    ParseOutcome parsed = parseRequest(body);
    if (!parsed.ok()) return makeError(ErrorKind::InvalidArgument, parsed.describe());
    base = parsed.request;
  }
  WorkPlan plan;
  plan.kind = kind;
  if (kind != WorkKind::Sequence) {
    plan.base = std::move(base);
    return plan;
  }
  if (frames < 1 || frames > kMaxSequenceFrames)
    return makeError(ErrorKind::InvalidArgument, "frames must be an integer in [1, " + std::to_string(kMaxSequenceFrames) + "]");
  constexpr double kMaxTime_s = 1e7;  // clouds.time_s's range
  const double last_s = base.clouds.time_s + (frames - 1) * timeStep_s;
  if (!std::isfinite(timeStep_s) || last_s < 0.0 || last_s > kMaxTime_s)
    return makeError(ErrorKind::InvalidArgument,
                     "time_step_s must keep every frame's clouds.time_s (time_s + i x time_step_s) in [0, 1e7]");
  plan.base = std::move(base);
  plan.frames = frames;
  plan.timeStep_s = timeStep_s;
  return plan;
}

}  // namespace cumulus
