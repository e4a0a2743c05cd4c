// Frustum culling of cloud particles, shared by clouds/cull.comp and the CPU tests (see
// shared/prelude.h for the rules). Planes come from the rows of the camera-relative
// view-projection (Vulkan clip space, depth 0..1): a point is inside when w + x >= 0, w - x >= 0,
// w + y >= 0, w - y >= 0 and z >= 0; there is no far plane (the cut-off fades particles out).

// Row r of a column-major matrix given as its four columns.
CUMULUS_FN Vec4 cullRow(Vec4 c0, Vec4 c1, Vec4 c2, Vec4 c3, int r) {
  return Vec4(c0[r], c1[r], c2[r], c3[r]);
}

// Whether the sphere lies wholly on the outer side of the plane (n, d): n . x + d < 0 inside.
CUMULUS_FN bool sphereOutside(Vec4 plane, Vec3 centre_m, Real radius_m) {
  Vec3 n = Vec3(plane);
  return dot(n, centre_m) + plane.w < -radius_m * length(n);
}

// Whether the sphere (centre_m, radius_m) may touch the frustum (conservative).
CUMULUS_FN bool sphereInFrustum(Vec4 c0, Vec4 c1, Vec4 c2, Vec4 c3, Vec3 centre_m, Real radius_m) {
  Vec4 x = cullRow(c0, c1, c2, c3, 0);
  Vec4 y = cullRow(c0, c1, c2, c3, 1);
  Vec4 z = cullRow(c0, c1, c2, c3, 2);
  Vec4 w = cullRow(c0, c1, c2, c3, 3);
  return !(sphereOutside(w + x, centre_m, radius_m) || sphereOutside(w - x, centre_m, radius_m) ||
           sphereOutside(w + y, centre_m, radius_m) || sphereOutside(w - y, centre_m, radius_m) ||
           sphereOutside(z, centre_m, radius_m));
}
