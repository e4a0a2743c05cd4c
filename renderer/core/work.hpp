#pragma once
// The kinds of work one request can ask for, shared by `cumulus render --kind` and the service's
// jobs: a frame (whatever camera.kind says), a panorama (camera.kind "equirect"), a cube map
// ("cubemap"), or a sequence of frames whose clouds.time_s steps by a fixed amount.
#include <string>

#include "common/result.hpp"
#include "core/request.hpp"

namespace cumulus {

enum class WorkKind { Frame, Panorama, Cubemap, Sequence };

const char* toString(WorkKind kind);  // "frame", "panorama", "cubemap", "sequence"
Result<WorkKind> parseWorkKind(const std::string& name);

inline constexpr int kMaxSequenceFrames = 10000;

// The requests a kind renders, made one at a time (a sequence's frames differ only in time, and
// copying a request per frame would copy its weather map, up to 24 MB, thousands of times).
struct WorkPlan {
  WorkKind kind = WorkKind::Frame;
  RenderRequest base;  // frame 0
  int frames = 1;
  double timeStep_s = 0.0;
  RenderRequest frame(int i) const;  // base with clouds.time_s + i * timeStep_s
};

// Panorama and cube map set camera.kind (a request naming the other environment map is an error
// on camera.kind) and derive output.height from output.width (2:1, and 6 faces); a sequence has
// `frames` frames at clouds.time_s + i * timeStep_s (a negative step runs time backwards; every
// frame's time must stay in clouds.time_s's range). Errors name the offending parameter
// ("frames", "time_step_s", or the request field the kind makes invalid).
Result<WorkPlan> planWork(WorkKind kind, const RenderRequest& request, int frames = 1, double timeStep_s = 0.0);

}  // namespace cumulus
