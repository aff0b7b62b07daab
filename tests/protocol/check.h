/* check.h - kept so the tests that include "check.h" from tests/protocol
 * (firmware, hil) find the one shared header, tests/check.h. */
#include "../check.h"
