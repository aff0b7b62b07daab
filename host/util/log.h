/* log.h - leveled logging for the host program
 *
 * -v raises the level by one (info -> debug -> trace). Messages go to
 * stderr, prefixed with the program name; a progress bar, when shown,
 * is cleared first so lines never interleave with it.
 */
#ifndef OGM_LOG_H
#define OGM_LOG_H

enum log_level { LOG_ERROR, LOG_WARN, LOG_INFO, LOG_DEBUG, LOG_TRACE };

void log_set_level(int level);
int log_get_level(void);
void log_msg(int level, const char *fmt, ...)
        __attribute__((format(printf, 2, 3)));

/* A status line (the capture's progress bar) kept as the last line of a
 * terminal: log messages are printed above it and it is redrawn after
 * each. NULL ends it, leaving its last state on screen. */
void log_status(const char *line);

/* The progress line of a long run (separate, evaluate, report, remerge):
 * nothing for its first PROGRESS_DELAY_S seconds (a quick run stays
 * quiet), then on a terminal a status line with a bar, the count, and
 * the ETA in wall time with the expected finish from the rate so far;
 * without one a log line at most every every_s seconds (capture's
 * format). log_progress_step has the shape of the engines' progress
 * callbacks: pass it with the struct as the context. */
#define LOG_PROGRESS_DELAY_S 2.0
struct log_progress {
	char what[32]; /* "directions", "bands", ... */
	int mode;      /* 1 status line, 0 log lines, -1 off */
	double every_s, t0, last;
	int shown;
};
/* mode -1 auto (a status line when stderr is a terminal), 0 off, 1 on;
 * every_s <= 0: 60 s. */
void log_progress_start(struct log_progress *p, const char *what, int mode,
                        double every_s);
void log_progress_step(void *p, unsigned done, unsigned total);
void log_progress_end(struct log_progress *p);

#define log_error(...) log_msg(LOG_ERROR, __VA_ARGS__)
#define log_warn(...) log_msg(LOG_WARN, __VA_ARGS__)
#define log_info(...) log_msg(LOG_INFO, __VA_ARGS__)
#define log_debug(...) log_msg(LOG_DEBUG, __VA_ARGS__)
#define log_trace(...) log_msg(LOG_TRACE, __VA_ARGS__)

#endif /* OGM_LOG_H */
