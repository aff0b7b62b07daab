/* test_number.c - one rule for a number from outside (common/number.h)
 *
 * Our-code-only test: what is a number (decimal, signed, with a point or
 * an exponent) and what strtod() alone would also take but a user or a
 * file never means (blanks, hexadecimal, inf, nan, nothing, overflow,
 * trailing text). */
#include "common/number.h"
#include "../check.h"

static void good(const char *s, double want)
{
	double v = -12345;
	CHECK(!ogm_number_parse(s, &v) && v == want, "'%s' -> %g, want %g", s,
	      v, want);
}

static void bad(const char *s)
{
	double v;
	CHECK(ogm_number_parse(s, &v), "'%s' taken as %g", s, v);
}

int main(void)
{
	good("0", 0);
	good("15", 15);
	good("-2.5", -2.5);
	good("+3", 3);
	good(".5", 0.5);
	good("1e-3", 1e-3);
	good("2.5E2", 250);
	bad("");
	bad(" 2");
	bad("2 ");
	bad("2abc");
	bad("0x10");
	bad("0X1p3");
	bad("inf");
	bad("-infinity");
	bad("nan");
	bad("1e999");
	bad("1,5");
	bad("1/400");
	bad("e");
	bad("-");
	return check_report();
}
