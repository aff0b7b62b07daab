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

#define log_error(...) log_msg(LOG_ERROR, __VA_ARGS__)
#define log_warn(...) log_msg(LOG_WARN, __VA_ARGS__)
#define log_info(...) log_msg(LOG_INFO, __VA_ARGS__)
#define log_debug(...) log_msg(LOG_DEBUG, __VA_ARGS__)
#define log_trace(...) log_msg(LOG_TRACE, __VA_ARGS__)

#endif /* OGM_LOG_H */
