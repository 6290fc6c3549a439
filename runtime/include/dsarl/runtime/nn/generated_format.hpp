// The contract between generated kernels and these runtime headers.
#pragma once

namespace dsarl {

// Generated code fills the runtime's table structs (q::DenseLayer, q::Policy,
// f::DenseLayer, ...) by aggregate initialization and follows the runtime's
// conventions, so it is valid only against headers of the format it was
// generated for. Bump this whenever such a struct or convention changes.
// Every generated header static_asserts it: a stale kernel then fails to
// compile with one message saying to regenerate it, instead of errors deep
// inside its tables.
inline constexpr int kGeneratedCodeFormat = 1;

}  // namespace dsarl
