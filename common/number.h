/* number.h - a number as users and files write it
 *
 * Options, plan values, CSV angles and camera control values are decimal
 * numbers. strtod() alone also reads leading blanks, hexadecimal ("0x10"
 * is 16), "inf", "nan" and an empty text (as 0); every reader of a number
 * from outside refuses those through here, so one rule holds everywhere.
 */
#ifndef OGM_NUMBER_H
#define OGM_NUMBER_H

/* The whole of s one finite decimal number (digits, sign, point,
 * exponent) into *v: 0, or -1 for anything else (*v then undefined). */
int ogm_number_parse(const char *s, double *v);

#endif /* OGM_NUMBER_H */
