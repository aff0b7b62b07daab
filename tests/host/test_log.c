/* test_log.c - log messages go above the status line (progress bar), and
 * the progress of long runs (log_progress) without a terminal
 *
 * Kind: our-code-only test. */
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

/* Without a terminal: nothing in the first LOG_PROGRESS_DELAY_S (a quick
 * run stays quiet), then a line, none again within every_s but the last
 * one; an off one never says anything. */
static struct log_progress p_lines, p_off;

static void progress_quick(void)
{
	log_progress_start(&p_lines, "rows", 1, 60);
	log_progress_start(&p_off, "rows", 0, 60);
	for (unsigned i = 1; i <= 100; i++)
		log_progress_step(&p_lines, i, 400);
}

static void progress_slow(void)
{
	log_progress_step(&p_lines, 200, 400);
	log_progress_step(&p_lines, 300, 400);
	log_progress_step(&p_off, 300, 400);
	log_progress_step(&p_lines, 400, 400);
	log_progress_step(&p_off, 400, 400);
	log_progress_end(&p_lines);
	log_progress_end(&p_off);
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
	grab(progress_quick, out, sizeof out);
	CHECK(!strcmp(out, ""), "a quick run printed '%s'", out);
	usleep((useconds_t)(LOG_PROGRESS_DELAY_S * 1e6) + 100000);
	grab(progress_slow, out, sizeof out);
	CHECK(!strncmp(out, "ogm: 200/400 rows, ETA 0:00:0", 29) &&
	              strstr(out, ", done ") &&
	              strstr(out, "\nogm: 400/400 rows, ETA 0:00:00, done ") &&
	              !strstr(out, "300/400"),
	      "got '%s'", out);
	return check_report();
}
