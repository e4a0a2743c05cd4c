#pragma once
// The kinds of work one request can ask for, shared by `cumulus render --kind` and the service's
// jobs: a frame (whatever camera.kind says), a panorama (camera.kind "equirect"), a cube map
// ("cubemap"), or a sequence of frames whose clouds.time_s steps by a fixed amount.
#include <string>
#include <vector>

#include "common/result.hpp"
#include "core/request.hpp"

namespace cumulus {

enum class WorkKind { Frame, Panorama, Cubemap, Sequence };

const char* toString(WorkKind kind);  // "frame", "panorama", "cubemap", "sequence"
Result<WorkKind> parseWorkKind(const std::string& name);

inline constexpr int kMaxSequenceFrames = 10000;

// The requests to render, in order. Panorama and cube map set camera.kind (a request naming the
// other environment map is an error on camera.kind) and derive
// output.height from output.width (2:1, and 6 faces); a sequence gives `frames` requests with
// clouds.time_s + i * timeStep_s (a negative step runs time backwards; every frame's time must
// stay in clouds.time_s's range). Errors name the offending parameter ("frames", "time_step_s",
// or the request field the kind makes invalid).
Result<std::vector<RenderRequest>> planWork(WorkKind kind, const RenderRequest& request, int frames = 1,
                                            double timeStep_s = 0.0);

}  // namespace cumulus
