// What the particle pass's vertex shader (clouds/particles.vert, which defines
// CLOUD_PARTICLE_VERTEX) hands each fragment (clouds/particles.frag, clouds/particles_volume.frag):
// the point on the proxy, and the particle and its light as flat values. The particle travels
// here rather than being read by index from its storage buffer in the fragment shader: lavapipe
// loads a storage buffer at an index that differs between invocations one lane at a time, behind
// a branch per lane, while a flat input is one value per triangle. (Read from the buffer, the
// particle's 24 floats per fragment were ~1/3 of the particle pass on lavapipe.)
#ifdef CLOUD_PARTICLE_VERTEX
#define CLOUD_VARYING out
#else
#define CLOUD_VARYING in
#endif
// The fragment's view ray, unnormalised: the camera-relative point on the silhouette polygon, or
// near a particle the view ray through the screen point (viewRayAtNdc). Only its direction counts.
layout(location = 0) CLOUD_VARYING vec3 varyingViewPos;
layout(location = 1) flat CLOUD_VARYING uint varyingIndex;  // the particle's index (its grid of sun depth readings)
layout(location = 2) flat CLOUD_VARYING vec4 varyingLight[5];      // CloudParticleLight, member by member
layout(location = 7) flat CLOUD_VARYING vec4 varyingParticle[6];   // CloudParticle, member by member
#undef CLOUD_VARYING

#ifndef CLOUD_PARTICLE_VERTEX
CloudParticle particleOfFragment() {
  return CloudParticle(varyingParticle[0], varyingParticle[1], varyingParticle[2], varyingParticle[3], varyingParticle[4],
                       varyingParticle[5]);
}

ParticleLight lightOfFragment() {
  return ParticleLight(varyingLight[0], varyingLight[1].rgb, varyingLight[2].rgb, varyingLight[3].rgb, varyingLight[4].x,
                       varyingLight[4].y, varyingLight[4].zw, varyingIndex);
}
#endif
