/* text.c - text encoded for the terminal, HTML and JSON (see text.h) */
#include "common/text.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* Length of the valid UTF-8 sequence at s (at most n bytes), 0 if the byte
 * at s does not start one. */
static size_t utf8_len(const unsigned char *s, size_t n)
{
	uint32_t cp;
	size_t len;

	if (s[0] < 0x80)
		return s[0] ? 1 : 0;
	if (s[0] >= 0xc2 && s[0] <= 0xdf)
		len = 2, cp = s[0] & 0x1f;
	else if (s[0] >= 0xe0 && s[0] <= 0xef)
		len = 3, cp = s[0] & 0x0f;
	else if (s[0] >= 0xf0 && s[0] <= 0xf4)
		len = 4, cp = s[0] & 0x07;
	else
		return 0;
	if (len > n)
		return 0;
	for (size_t i = 1; i < len; i++) {
		if ((s[i] & 0xc0) != 0x80)
			return 0;
		cp = cp << 6 | (s[i] & 0x3f);
	}
	if ((len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
	    (cp >= 0xd800 && cp <= 0xdfff) || cp > 0x10ffff)
		return 0; /* overlong, surrogate, beyond Unicode */
	return len;
}

int ogm_text_utf8(const char *s, size_t n, size_t *bad)
{
	const unsigned char *u = (const unsigned char *)s;

	for (size_t i = 0; i < n;) {
		size_t k = utf8_len(u + i, n - i);
		if (!k) {
			if (bad)
				*bad = i;
			return 0;
		}
		i += k;
	}
	return 1;
}

/* One character of s at *i, terminal-encoded into out (at least 5 bytes:
 * "\xNN" + NUL, or a UTF-8 sequence); returns its length and advances *i. */
static size_t terminal_char(const unsigned char *s, size_t n, size_t *i,
                            char *out)
{
	static const char hex[] = "0123456789abcdef";
	unsigned char c = s[*i];
	size_t k = utf8_len(s + *i, n - *i);

	/* C0 controls and DEL, except newline and tab; C1 controls
	 * (U+0080..U+009F, 0xc2 0x80..0x9f), which terminals also obey */
	int control = (k == 1 &&
	               ((c < 0x20 && c != '\n' && c != '\t') || c == 0x7f)) ||
	              (k == 2 && c == 0xc2 && s[*i + 1] < 0xa0);
	if (k && !control) {
		memcpy(out, s + *i, k);
		*i += k;
		return k;
	}
	out[0] = '\\';
	out[1] = 'x';
	out[2] = hex[c >> 4];
	out[3] = hex[c & 15];
	*i += 1; /* a C1 control's second byte is escaped on its own turn */
	return 4;
}

char *ogm_text_terminal(char *buf, size_t cap, const char *s)
{
	const unsigned char *u = (const unsigned char *)s;
	size_t n = strlen(s), i = 0, o = 0;
	char ch[8];

	if (!cap)
		return buf;
	while (i < n) {
		size_t k = terminal_char(u, n, &i, ch);
		if (o + k >= cap)
			break;
		memcpy(buf + o, ch, k);
		o += k;
	}
	buf[o] = 0;
	return buf;
}

void ogm_text_put_terminal(FILE *f, const char *s)
{
	const unsigned char *u = (const unsigned char *)s;
	size_t n = strlen(s), i = 0;
	char ch[8];

	while (i < n) {
		size_t k = terminal_char(u, n, &i, ch);
		fwrite(ch, 1, k, f);
	}
}

void ogm_text_fprintf(FILE *f, const char *fmt, ...)
{
	char text[4096];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(text, sizeof text, fmt, ap);
	va_end(ap);
	ogm_text_put_terminal(f, text);
}

void ogm_text_put_html(FILE *f, const char *s)
{
	for (; s && *s; s++) {
		const char *e = *s == '&'    ? "&amp;"
		                : *s == '<'  ? "&lt;"
		                : *s == '>'  ? "&gt;"
		                : *s == '"'  ? "&quot;"
		                : *s == '\'' ? "&#39;"
		                             : NULL;
		if (e)
			fputs(e, f);
		else
			fputc(*s, f);
	}
}
