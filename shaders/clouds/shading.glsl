// One particle at one pixel, shared by the particle fragment shaders: the view ray against the
// ellipsoid (cut flat at the cloud base), optical depth from the reference particle's LUT,
// single scattering (LUT x phase) plus multiple scattering (LUT) in the sunlight that reaches
// the particle, the light diffusing to it through the rest of its cloud (lib/diffusion.glsl),
// an ambient skylight term, then the air in front. Needs clouds/common.glsl.

// Where the light of the pixel's point turns from that of the particle's surface on its sun ray
// (at the outline) to the pixel's own, with the other particles inside the particle (inside),
// in the rim measure e (lib/silhouette.glsl): from the mean eroded rim (e = SIL_DEPTH / 2) to the
// deepest (SIL_DEPTH). Chosen on clouds_above and clouds_backlit for the light at the centre's
// sun ray; kept for the point's own, which the Monte Carlo reference prefers to the overlap there.
const Real OUTLINE_LIGHT_E0 = 0.5 * SIL_DEPTH;
const Real OUTLINE_LIGHT_E1 = SIL_DEPTH;

// Flat per-particle inputs (the vertex shader evaluates them once per particle).
struct ParticleLight {
  Vec4 sun;                  // rgb: solar irradiance x transmittance at the particle; a: occlusion
  Vec3 ambient;              // isotropic ambient radiance
  Vec3 aerialTransmittance;  // of the air between the camera and the particle
  Vec3 aerialInscatter;
  Real multiplePerOpacity;   // the multiple-scattering LUT over the particle's disc, per unit opacity (clouds/light.comp)
  Real leakRate;             // the diffusing light's loss through the cloud's sides per unit depth towards the sun (clouds/light.comp)
  Vec2 gridExtent;           // its extent across the sun, for its grid of sun depth readings (clouds/light.comp)
  uint index;                // the particle's index (its grid of sun depth readings, clouds/common.glsl)
};

// Distance from the camera along dir to the ground (seen from above the layer, near the
// horizon), or "infinity" when the ray misses it.
Real groundAlong(Vec3 dir) {
  Real d = distanceToGround(atmosphere, frame.cameraPosition_m.xyz, dir);
  return d >= 0.0 ? d : 3.0e38;
}

struct ParticleFragment {
  bool hit;
  Real front_m, back_m;  // the chord along the view ray, metres from the camera
  Real tau;              // its optical depth
  Vec3 color;            // premultiplied radiance reaching the camera (after the air in front)
};

// `dir`: unit view direction in the camera-relative frame (camera at the origin); `ground`: the
// distance along it to the ground (groundAlong(dir)), which hides what lies beyond.
ParticleFragment shadeParticle(CloudParticle p, Vec3 dir, Real ground, ParticleLight light) {
  ParticleFragment f;
  f.hit = false;
  // Into the particle's unit-sphere frame: rows are the axes divided by the radii.
  Vec3 rel = -p.centre_m.xyz;
  Vec3 q = toParticleUnits(p, rel);
  Vec3 dq = toParticleUnits(p, dir);
  // The chord of the cut solid (sphere and flat base at y = extra.y of the unit sphere), t in
  // metres along the world ray (lib/silhouette.glsl), then what the camera and the ground let be
  // seen of it.
  Real a = dot(dq, dq);
  Real cut = p.extra.y;
  CutSphereChord chord = cutSphereChord(q, dq, cut);
  if (chord.rho2 >= 1.0 || chord.levelBelow) return f;
  Real tMid = chord.tMid, halfChord = chord.halfChord;
  Real t0Solid = chord.t0, t1Solid = chord.t1;
  Real t0 = max(t0Solid, 0.0);  // the camera may be inside the particle
  Real t1 = min(t1Solid, ground);
  if (t1 <= t0) return f;
  Real sigma = p.centre_m.w;
  if (cloudFrame.lut.z > 0.5) {
    // Test medium: homogeneous, emitting the source extra.w, no air in front (checks blending
    // against an exact ray march; see tests/clouds_gpu_test.cpp).
    f.tau = sigma * (t1 - t0);
    f.color = Vec3(p.extra.w) * (1.0 - exp(-f.tau));
  } else {
    Vec3 entry = normalize(q + dq * t0);
    Vec3 sunQ = toParticleUnits(p, cloudFrame.toSun.xyz);  // unit-sphere units per metre
    // Optical depth: the LUT's mean density along the chord times the particle's extinction and
    // the world length of the (cut) chord; scattering from the homogeneous-sphere LUTs.
    ParticleRay ray = particleRay(p, entry, normalize(dq), normalize(sunQ));
    Real density = ray.density;
    // The outline broken into billows (lib/silhouette.glsl): near the rim (of the sphere, or of
    // the flat base where it shortens the chord) the opacity falls to 0 inside a noisy rim.
    Real e = silhouetteRim(chord.rho2, (t1Solid - t0Solid) / (2.0 * halfChord));
    // How much billowing can be drawn: the pixel against the radius of the outline the camera
    // sees (the geometric mean of its axes: its area is pi x the product of the radii x |dq|).
    Real pixelAngle_rad = cloudFrame.lut.w;
    Real seenRadius = sqrt(p.axisX.w * p.axisY.w * p.axisZ.w * sqrt(a));
    Real detail = silhouetteDetail(pixelAngle_rad * max(tMid, 0.0) / seenRadius);
    Real outline = 1.0;
    // From inside a particle every ray passes within the camera's distance of the centre, so the
    // rim would cut holes into the fog around the camera: the outline fades out as the camera
    // comes within 1.3 of the radius and is gone at 0.9 (the particle grows to its ellipsoid).
    Real outside = smoothstep(0.81, 1.69, dot(q, q));
    if (outside > 0.0 && silhouetteNear(e)) {
      // The transition's width from how fast e changes towards the neighbouring pixels (rays a
      // pixel aside across the view ray: the same on every device and in the compute path, which
      // has no derivatives).
      Real softness = silhouetteSoftness(silhouetteRimStep(q, e, toParticleUnits(p, dir + silhouettePixelSide(dir, 0) * pixelAngle_rad),
                                                           toParticleUnits(p, dir + silhouettePixelSide(dir, 1) * pixelAngle_rad), cut));
      Vec3 middle = q + dq * (0.5 * (t0Solid + t1Solid));
      Real n = detail > 0.0 ? silhouetteNoise(middle * inversesqrt(max(dot(middle, middle), 1e-12)), UInt(p.column.z)) : 0.5;
      outline = mix(1.0, silhouetteCoverage(e, n, softness, detail), outside);
    }
    f.tau = sigma * density * (t1 - t0);
    // On the opacity, not the optical depth: a chord of optical depth 20 would stay opaque down to
    // a twentieth of its depth and the rim would alias.
    if (outline < 1.0) f.tau = -log(1.0 - outline * (1.0 - exp(-f.tau)));
    if (f.tau < 1e-4) return f;  // eroded by the billows: invisible, as below
    Real opacity = 1.0 - exp(-f.tau);
    Real phase = henyeyGreenstein(cloudFrame.toSun.w, dot(cloudFrame.toSun.xyz, dir));
    // Sunlight: the direct beam, shadowed by the occluders between the particle and the sun
    // (direct, below), scattered once (LUT x phase, per pixel: forward-scattering rims and silver
    // linings) and many times inside the particle. The multiple-scattering LUT is used as its
    // mean over the particle's disc per unit opacity, times this pixel's opacity (heuristic):
    // per ray it is the pattern of an isolated sphere, dark in the middle where the particle
    // shadows itself, which on every particle of a cloud read as rings; in a cloud that
    // self-shadowing is the cloud's, and the diffusion term below carries it.
    Real multiple = light.multiplePerOpacity * opacity;
    // The light scattered elsewhere in the cloud, passed on as far as the particle is opaque, at
    // the point the pixel sees (a mean free path into the chord, or its middle): the particle's
    // own optical depth towards and away from the sun from there (its mean chord density), the
    // other particles' from the sun depth maps (its grid, below; beyond both maps, the
    // light-occlusion walk's extra.z, extra.w). The particle's own path ends at its flat base where
    // that comes first.
    Real tPoint = t0 + min(0.5 * (t1 - t0), 1.0 / max(sigma * density, 1e-6));
    Vec3 point = q + dq * tPoint;
    Vec2 selfPath_m = distancesToUnitSphere(point, sunQ);
    if (abs(sunQ.y) > 1e-12) {
      Real toCut_m = (cut - point.y) / sunQ.y;  // along +sun when > 0, along -sun when < 0
      if (toCut_m > 0.0) selfPath_m.x = min(selfPath_m.x, toCut_m); else selfPath_m.y = min(selfPath_m.y, -toCut_m);
    }
    Real selfSigma = sigma * cloudFrame.diffusion.y;
    // The direct sunlight across the particle (the sun depth map, read at the particle's grid of
    // nodes where the sun's rays through them leave it, interpolated at the pixel's point): the
    // silver lining of a back-lit cloud and the lit side of a wide one are thinner than a
    // particle, which the per-particle occlusion cannot show. The light diffusing through the
    // cloud's column along the sun (below) takes the other particles' depths from the map too:
    // the column through the pixel's point is the cloud's (the walk's is the particle's centre's,
    // smoothed over its neighbours, and wide bases seen from below showed each particle's grey).
    Vec4 node = sunGridRead(p, light.index, light.gridExtent, dir * tPoint);
    // The neighbours overlapping the particle shade the pixel's point over the part of the
    // particle's chord along the sun between it and the exit (lib/sun_depth.glsl, overlap): in the
    // direct light and as depth towards the sun rather than away from it. Without them the bodies
    // of back-lit clouds, whose stacked particles overlap, were lit through their neighbours and
    // reflected light back from the slab's side the sun had not reached. Towards the outline the
    // overlap gives way: a rim pixel's point lies at the particle's side, which inside a cloud is
    // deep among its neighbours, and each particle's outline drew a dark ring over the lit tops
    // around it. There the light is that of the particle's surface where the point's sun ray
    // leaves it (the overlap's share fades out). (It was the surface's where the centre's sun ray leaves it, the particle's
    // brightest: against the Monte Carlo reference every particle inside a cloud had a bright
    // outline, single scattering in the darkest half of the frame 4-10 x the reference's, and the
    // correlation 0.70-0.78; README, "Checking the light".) The overlap is weighted by the map's
    // share (sunGridNodeValue).
    Real pixelShare = smoothstep(OUTLINE_LIGHT_E0, OUTLINE_LIGHT_E1, e);
    Vec3 here = sunGridNodeLight(node, pixelShare * selfPath_m.x / max(selfPath_m.x + selfPath_m.y, 1e-6));
    Real direct = here.x, othersToward = here.y, othersAway = here.z;
    // What has not left through the cloud's sides on the way from the sun (lib/diffusion.glsl,
    // lateralLeakRate; once per particle in clouds/light.comp).
    Real leak = exp(-light.leakRate * (othersToward + selfSigma * selfPath_m.x));
    Vec2 fluxes = cloudDiffuseFluxes(othersToward, selfSigma * selfPath_m.x, selfSigma * selfPath_m.y, othersAway, direct, leak,
                                     cloudFrame.diffusion.x);
    // Per unit area of the cloud's surface rather than of the beam (lib/diffusion.glsl,
    // slabExitFactor): a property of the particle's columns, computed once per particle on the
    // CPU (clouds::exitFactor, column.w).
    Real exitFactor = p.column.w;
    Real diffuse = diffuseRadianceTowards(fluxes, dir, cloudFrame.toSun.xyz) * opacity * exitFactor;
    // The single-scattering LUT holds the whole chord's light: where the outline erodes the chord
    // its light goes with its opacity (outline x), or a rim of almost no opacity would keep the
    // whole chord's light, and volume-aware blending, which merges by density, spread that over
    // the opaque particle behind it: outlines ten times brighter than the cloud, in stair steps.
    Real single = particleSingleScattering(ray) * outline;
    Vec3 radiance = light.sun.rgb * ((single * phase + multiple) * direct + diffuse);
    // Ambient light scattered by the particle: an opaque non-absorbing particle in an isotropic
    // field of radiance L sends L back (heuristic scale in lut.y).
    radiance += light.ambient * (cloudFrame.lut.y * opacity);
    // The air between the particle and the camera.
    f.color = radiance * light.aerialTransmittance + light.aerialInscatter * opacity;
  }
  if (f.tau < 1e-4) return f;  // invisible: opacity below 1e-4
  f.hit = true;
  f.front_m = t0;
  f.back_m = t1;
  return f;
}
