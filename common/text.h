/* text.h - text on its way out: terminal, HTML, JSON
 *
 * Names of files, directories, samples and plans come from users and other
 * rigs and may hold any bytes. Everything that prints, writes HTML or
 * stores JSON passes them through here (docs/formats.md "Guarantees"):
 * - terminal: control characters and bytes that are not UTF-8 are shown
 *   as \xNN, so a name cannot move the cursor, clear the screen or retitle
 *   the window; newline and tab stay;
 * - HTML: & < > " ' become entities;
 * - JSON: only valid UTF-8 can be stored (jansson refuses the rest), so a
 *   command refuses such a name up front, naming it with the terminal
 *   encoding, rather than dropping it.
 */
#ifndef OGM_TEXT_H
#define OGM_TEXT_H

#include <stddef.h>
#include <stdio.h>

/* Writes s to f encoded for a terminal (see above). */
void ogm_text_put_terminal(FILE *f, const char *s);
/* printf to f, the whole text encoded for a terminal (a longer text than
 * 4 KiB is cut): for messages that hold names from users. */
void ogm_text_fprintf(FILE *f, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));
/* s encoded for a terminal into buf (cap bytes, always NUL-terminated;
 * cut at a character boundary if it does not fit). Returns buf. */
char *ogm_text_terminal(char *buf, size_t cap, const char *s);
/* 1 if the n bytes at s are valid UTF-8 without NUL (overlong forms,
 * surrogates and code points above U+10FFFF are invalid); else 0 and
 * *bad (if not NULL) is the offset of the first invalid byte. */
int ogm_text_utf8(const char *s, size_t n, size_t *bad);
/* Writes s to f HTML-escaped (& < > " '); NULL writes nothing. */
void ogm_text_put_html(FILE *f, const char *s);

#endif /* OGM_TEXT_H */
