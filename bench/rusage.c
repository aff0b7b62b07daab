/* rusage.c - bench_rusage: wall time and peak RSS of one command
 *
 *   bench_rusage OUT.json CMD [ARGS...]
 *
 * Runs CMD (stdin, stdout, stderr inherited), waits for it with wait4()
 * and writes its wall time (CLOCK_MONOTONIC around fork/wait), user and
 * system CPU time, peak resident set size (ru_maxrss, KiB) and exit
 * status to OUT.json. Exits with CMD's status (128 + signal if killed).
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
	struct rusage ru;
	int status = 0, code;
	double t0, t1;
	pid_t pid;
	FILE *f;

	if (argc < 3) {
		fprintf(stderr, "usage: bench_rusage OUT.json CMD [ARGS...]\n");
		return 2;
	}
	t0 = now_s();
	pid = fork();
	if (pid < 0) {
		perror("bench_rusage: fork");
		return 1;
	}
	if (pid == 0) {
		execvp(argv[2], argv + 2);
		fprintf(stderr, "bench_rusage: %s: %s\n", argv[2],
		        strerror(errno));
		_exit(127);
	}
	while (wait4(pid, &status, 0, &ru) < 0)
		if (errno != EINTR) {
			perror("bench_rusage: wait4");
			return 1;
		}
	t1 = now_s();
	code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
	f = fopen(argv[1], "w");
	if (!f) {
		perror(argv[1]);
		return 1;
	}
	fprintf(f,
	        "{\"wall_s\": %.6f, \"user_s\": %.6f, \"sys_s\": %.6f, "
	        "\"maxrss_kb\": %ld, \"status\": %d}\n",
	        t1 - t0, ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec,
	        ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec, ru.ru_maxrss,
	        code);
	if (fclose(f)) {
		perror(argv[1]);
		return 1;
	}
	return code;
}
