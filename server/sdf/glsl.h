// The C++ side of the GLSL/C++ common subset (DESIGN.md "One source of truth"): includes
// the shared distance library from shaders/sdf/ as C++ inside dfm::sdf::glsl, with GLM
// standing in for GLSL's built-in types and functions.
#pragma once

#ifndef GLM_FORCE_SWIZZLE
#define GLM_FORCE_SWIZZLE
#endif
#ifndef GLM_FORCE_INTRINSICS
#define GLM_FORCE_INTRINSICS
#endif
#include <glm/glm.hpp>

namespace dfm::sdf::glsl {

using glm::vec2;
using glm::vec3;
using glm::vec4;
using glm::abs;
using glm::clamp;
using glm::cross;
using glm::dot;
using glm::length;
using glm::max;
using glm::min;
using glm::mix;
using glm::mod;
using glm::smoothstep;
using glm::sqrt;
using glm::sign;
using glm::floor;
using glm::round;
using glm::cos;
using glm::sin;
using glm::pow;
using glm::atan;
using glm::acos;
using glm::fract;
// GLSL's unsigned integer (the noise hash in operators.glsl); arithmetic wraps modulo
// 2^32 in both languages.
using uint = unsigned int;

// GLSL has no `inline`; internal linkage gives every translation unit its own copy
// (which the optimizer inlines) without multiple-definition errors.
namespace {
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include "sdf/primitives.glsl"
#include "sdf/transforms.glsl"
#include "sdf/operators.glsl"
#include "sdf/texturing.glsl"
#pragma GCC diagnostic pop
}  // namespace

}  // namespace dfm::sdf::glsl
