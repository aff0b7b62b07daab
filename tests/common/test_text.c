/* test_text.c - names reach the terminal, HTML and JSON encoded
 *
 * Exact outputs for control characters (C0, DEL, C1), invalid and overlong
 * UTF-8, surrogates, valid multi-byte text, HTML metacharacters, and a
 * buffer too small for the encoding. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/text.h"
#include "../check.h"

static void term(const char *in, const char *want)
{
	char buf[256];
	ogm_text_terminal(buf, sizeof buf, in);
	CHECK(!strcmp(buf, want), "'%s' -> '%s', want '%s'", in, buf, want);
	/* the stream forms write the same bytes: the text, and the text as
	 * a printf argument after a format with a newline */
	char *mem = NULL;
	size_t n = 0;
	FILE *f = open_memstream(&mem, &n);
	ogm_text_put_terminal(f, in);
	ogm_text_fprintf(f, "[%s]\n", in);
	fclose(f);
	char want2[600];
	snprintf(want2, sizeof want2, "%s[%s]\n", want, want);
	CHECK(mem && !strcmp(mem, want2), "stream: '%s'", mem ? mem : "");
	free(mem);
}

int main(void)
{
	term("plain name.exr", "plain name.exr");
	term("line\nnext\ttab", "line\nnext\ttab");
	term("evil\033]0;owned\007.exr", "evil\\x1b]0;owned\\x07.exr");
	term("\r\b\x7f", "\\x0d\\x08\\x7f");
	term("c1 \xc2\x9b"
	     "31m",
	     "c1 \\xc2\\x9b31m"); /* CSI in C1 form */
	term("caf\xc3\xa9 \xe6\xb8\xac\xe5\xae\x9a \xf0\x9f\x98\x80",
	     "caf\xc3\xa9 \xe6\xb8\xac\xe5\xae\x9a \xf0\x9f\x98\x80");
	term("latin1 caf\xe9", "latin1 caf\\xe9");
	term("overlong \xc0\xaf", "overlong \\xc0\\xaf");
	term("surrogate \xed\xa0\x80", "surrogate \\xed\\xa0\\x80");
	term("cut \xe6\xb8", "cut \\xe6\\xb8");
	term("nbsp \xc2\xa0 ok", "nbsp \xc2\xa0 ok");

	size_t bad = 99;
	CHECK(ogm_text_utf8("caf\xc3\xa9", 5, &bad));
	CHECK(!ogm_text_utf8("caf\xe9!", 5, &bad));
	CHECK_EQ(bad, 3);
	CHECK(!ogm_text_utf8("a\0b", 3, &bad));
	CHECK_EQ(bad, 1);
	CHECK(!ogm_text_utf8("\xf4\x90\x80\x80", 4, &bad)); /* > U+10FFFF */
	CHECK(ogm_text_utf8("\xf4\x8f\xbf\xbf", 4, NULL));

	/* too small: cut at a whole encoded character, NUL-terminated */
	char small[6];
	ogm_text_terminal(small, sizeof small, "ab\033cd");
	CHECK(!strcmp(small, "ab"), "'%s'", small);
	ogm_text_terminal(small, sizeof small, "ab\xc3\xa9\xc3\xa9");
	CHECK(!strcmp(small, "ab\xc3\xa9"), "'%s'", small);

	char *h = NULL;
	size_t hn = 0;
	FILE *hf = open_memstream(&h, &hn);
	ogm_text_put_html(hf, "<img src=x onerror=\"alert('1')\">&amp;");
	ogm_text_put_html(hf, NULL);
	fclose(hf);
	CHECK(h && !strcmp(h, "&lt;img src=x onerror=&quot;alert(&#39;1&#39;)"
	                      "&quot;&gt;&amp;amp;"),
	      "%s", h);
	free(h);
	return check_report();
}
