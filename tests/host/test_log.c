/* test_log.c - log messages go above the status line (progress bar) */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "../check.h"
#include "util/log.h"

/* Everything log.c wrote to stderr while fn ran. */
static size_t grab(void (*fn)(void), char *buf, size_t cap)
{
	char path[] = "/tmp/test_log.XXXXXX";
	int fd = mkstemp(path), saved = dup(2);
	size_t n = 0;

	fflush(stderr);
	dup2(fd, 2);
	fn();
	fflush(stderr);
	dup2(saved, 2);
	close(saved);
	lseek(fd, 0, SEEK_SET);
	n = (size_t)read(fd, buf, cap - 1);
	buf[n] = 0;
	close(fd);
	unlink(path);
	return n;
}

static void bar_and_message(void)
{
	log_status("[##  ] 1/2");
	log_warn("link lost");
	log_status("[####] 2/2");
	log_status(NULL);
	log_info("done");
}

static void plain(void)
{
	log_info("no bar");
}

int main(void)
{
	char out[512];
	/* The message clears the bar's line, prints, and redraws the bar;
	 * the end leaves the last bar on its own line. */
	const char *want = "\r[##  ] 1/2\033[K"
	                   "\r\033[Kogm: warning: link lost\n[##  ] 1/2"
	                   "\r[####] 2/2\033[K\n"
	                   "ogm: done\n";

	log_set_level(LOG_INFO);
	grab(bar_and_message, out, sizeof out);
	CHECK(!strcmp(out, want), "got '%s'", out);
	grab(plain, out, sizeof out);
	CHECK(!strcmp(out, "ogm: no bar\n"), "got '%s'", out);
	return check_report();
}
