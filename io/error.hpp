#pragma once
// seqloc::Error is part of the public API (include/seqloc/error.hpp, installed); the
// libraries include it from here.
#include "seqloc/error.hpp"
