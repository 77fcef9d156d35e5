// A planted layering violation for the layering_planted tests: the loop (verify/loop/) must not
// include the run (verify/run/) above it.
#pragma once
#include "verify/run/run.hpp"
