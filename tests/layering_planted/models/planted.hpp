// A planted layering violation for the layering_planted test: models/ must not include qsf/.
#pragma once
#include "core/jet.hpp"
#include "qsf/flow.hpp"
