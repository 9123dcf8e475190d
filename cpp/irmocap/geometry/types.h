#pragma once
// Geometry types: GLM double precision. Millimetres for lengths, radians for angles.
// Note: glm matrices are column-major; m[c][r] is row r of column c.
#include <glm/glm.hpp>

namespace irmocap {

using Vec2d = glm::dvec2;
using Vec3d = glm::dvec3;
using Vec4d = glm::dvec4;
using Mat3d = glm::dmat3;
using Mat4d = glm::dmat4;

}  // namespace irmocap
