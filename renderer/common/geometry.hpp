#pragma once
// World-frame conventions: Y up, north = -Z, east = +X. Headings and azimuths are in degrees
// clockwise from north (seen from above), elevation and pitch in degrees above the horizon.
#include <cmath>
#include <glm/glm.hpp>

namespace cumulus {

inline constexpr double kPi = 3.14159265358979323846;
inline double radians(double deg) { return deg * kPi / 180.0; }

// Unit vector towards a compass direction at an elevation.
inline glm::dvec3 directionFromAzimuthElevation(double azimuth_deg, double elevation_deg) {
  const double az = radians(azimuth_deg), el = radians(elevation_deg);
  return {std::sin(az) * std::cos(el), std::sin(el), -std::cos(az) * std::cos(el)};
}

struct CameraBasis {
  glm::dvec3 forward, right, up;  // right-handed: right = forward x up
};

// Heading turns the view clockwise from north, pitch raises it, and positive roll banks the
// camera to the right about the view direction (its right side goes down, so the horizon
// appears turned counter-clockwise in the image).
inline CameraBasis cameraBasis(double heading_deg, double pitch_deg, double roll_deg) {
  CameraBasis b;
  b.forward = directionFromAzimuthElevation(heading_deg, pitch_deg);
  const double h = radians(heading_deg);
  const glm::dvec3 level_right{std::cos(h), 0.0, std::sin(h)};
  const glm::dvec3 level_up = glm::cross(level_right, b.forward);
  const double r = radians(roll_deg);
  b.right = level_right * std::cos(r) - level_up * std::sin(r);
  b.up = level_up * std::cos(r) + level_right * std::sin(r);
  return b;
}

}  // namespace cumulus
