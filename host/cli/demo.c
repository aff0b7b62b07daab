/* demo.c - `ogm demo`: ogm-sim + capture + separate + report */
#include "cli/demo.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "acquire/capture.h"
#include "util/log.h"
#include "ogm_err.h"
#include "rig/plan.h"
#include "cli/commands.h" // cmd_separate, cmd_analyze, cmd_evaluate, cmd_report
#include "link/session.h"

int demo_find_sim(char *buf, size_t cap)
{
	char self[PATH_MAX];
	ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
	char *slash;

	if (n <= 0)
		return OGM_ERR_NOT_FOUND;
	self[n] = 0;
	slash = strrchr(self, '/');
	if (!slash)
		return OGM_ERR_NOT_FOUND;
	*slash = 0;
	if ((size_t)snprintf(buf, cap, "%s/ogm-sim", self) >= cap)
		return OGM_ERR_OVERFLOW;
	return access(buf, X_OK) == 0 ? OGM_OK : OGM_ERR_NOT_FOUND;
}

int demo_sim_start(struct demo_sim *d, const char *ogm_sim,
                   const char *const *extra)
{
	const char *argv[32];
	int n = 0;

	memset(d, 0, sizeof *d);
	d->pid = -1;
	snprintf(d->dir, sizeof d->dir, "/tmp/ogm-sim-XXXXXX");
	if (!mkdtemp(d->dir)) {
		log_error("mkdtemp: %s", strerror(errno));
		return OGM_ERR_IO;
	}
	snprintf(d->link, sizeof d->link, "%s/link.sock", d->dir);
	snprintf(d->socket, sizeof d->socket, "%s/endpoint.sock", d->dir);
	argv[n++] = ogm_sim;
	argv[n++] = "serve";
	argv[n++] = "--link";
	argv[n++] = d->link;
	argv[n++] = "--socket";
	argv[n++] = d->socket;
	for (int i = 0; extra && extra[i] && n < 31; i++)
		argv[n++] = extra[i];
	argv[n] = NULL;
	d->pid = fork();
	if (d->pid < 0) {
		rmdir(d->dir);
		return OGM_ERR_IO;
	}
	if (d->pid == 0) {
		execv(ogm_sim, (char *const *)argv);
		fprintf(stderr, "ogm: cannot run %s: %s\n", ogm_sim,
		        strerror(errno));
		_exit(127);
	}
	/* Wall time: the sim is starting up, there is no rig time yet. The
	 * link socket is probed only once: ogm-sim takes one client. */
	for (int i = 0; i < 500; i++) {
		int status;
		struct stat sb;
		if (waitpid(d->pid, &status, WNOHANG) == d->pid) {
			log_error("%s exited at start (status %d)", ogm_sim,
			          WIFEXITED(status) ? WEXITSTATUS(status) : -1);
			d->pid = -1;
			demo_sim_stop(d);
			return OGM_ERR_IO;
		}
		if (stat(d->link, &sb) == 0 && stat(d->socket, &sb) == 0)
			return OGM_OK;
		usleep(20000);
	}
	log_error("%s did not open its sockets within 10 s", ogm_sim);
	demo_sim_stop(d);
	return OGM_ERR_TIMEOUT;
}

void demo_sim_stop(struct demo_sim *d)
{
	if (d->pid > 0) {
		int status;
		kill(d->pid, SIGTERM);
		for (int i = 0; i < 250; i++) {
			if (waitpid(d->pid, &status, WNOHANG) == d->pid) {
				d->pid = -1;
				break;
			}
			usleep(20000);
		}
		if (d->pid > 0) {
			kill(d->pid, SIGKILL);
			waitpid(d->pid, &status, 0);
		}
		d->pid = -1;
	}
	if (d->dir[0]) {
		unlink(d->link);
		unlink(d->socket);
		rmdir(d->dir);
		d->dir[0] = 0;
	}
}

int cmd_demo(int argc, char **argv)
{
	static const char usage[] =
	        "Usage: ogm demo [OPTIONS]\n"
	        "Run the whole pipeline with no hardware: start ogm-sim, "
	        "capture the default plan\n(648 directions x 6 exposures, "
	        "dark + white + sample) of a simulated sample in\nvirtual "
	        "time, separate it into the four components and write the "
	        "report.\n"
	        "  -o, --output DIR   where to put everything (default "
	        "ogm-demo-DATE)\n"
	        "  --sample NAME      simulated sample (default silk-red)\n"
	        "  --roi N            image size N x N (default 64; the "
	        "paper's is 512)\n"
	        "  --full             same as --roi 512\n"
	        "  --polarized        add the crossed and parallel passes "
	        "and the\n"
	        "                     polarization comparison (Table 3)\n"
	        "  --sim PATH         ogm-sim binary (default: next to ogm)\n";
	enum { O_SAMPLE = 256, O_ROI, O_FULL, O_SIMBIN, O_POL };
	static struct option opts[] = {
	        {"output", required_argument, 0, 'o'},
	        {"sample", required_argument, 0, O_SAMPLE},
	        {"roi", required_argument, 0, O_ROI},
	        {"full", no_argument, 0, O_FULL},
	        {"polarized", no_argument, 0, O_POL},
	        {"sim", required_argument, 0, O_SIMBIN},
	        {"help", no_argument, 0, 'h'},
	        {0, 0, 0, 0}};
	char simbin[PATH_MAX] = "", out[1024] = "", dataset[1100], sep[1100];
	const char *sample = "silk-red";
	unsigned roi = 64;
	int polarized = 0;
	struct demo_sim sim;
	struct session_opts so = {0};
	struct capture_opts co = {.yes = 1, .progress = -1};
	struct capture_stats st;
	struct session s;
	struct plan plan;
	int c, err;

	optind = 0;
	while ((c = getopt_long(argc, argv, "o:h", opts, NULL)) != -1) {
		switch (c) {
		case 'o':
			snprintf(out, sizeof out, "%s", optarg);
			break;
		case O_SAMPLE:
			sample = optarg;
			break;
		case O_ROI:
			roi = (unsigned)strtoul(optarg, NULL, 10);
			if (roi < 8 || roi > 4096) {
				fprintf(stderr, "ogm demo: --roi 8..4096\n");
				return 2;
			}
			break;
		case O_FULL:
			roi = 512;
			break;
		case O_POL:
			polarized = 1;
			break;
		case O_SIMBIN:
			snprintf(simbin, sizeof simbin, "%s", optarg);
			break;
		case 'h':
			printf("%s", usage);
			return 0;
		default:
			fprintf(stderr, "%s", usage);
			return 2;
		}
	}
	if (optind != argc) {
		fprintf(stderr, "%s", usage);
		return 2;
	}
	if (!simbin[0] && demo_find_sim(simbin, sizeof simbin)) {
		log_error("ogm-sim not found next to ogm (build the ogm-sim "
		          "target, or give --sim PATH)");
		return 1;
	}
	if (!out[0]) {
		time_t now = time(NULL);
		struct tm tm;
		char date[32];
		localtime_r(&now, &tm);
		strftime(date, sizeof date, "%Y%m%d-%H%M%S", &tm);
		snprintf(out, sizeof out, "ogm-demo-%s", date);
	}
	snprintf(dataset, sizeof dataset, "%s/dataset", out);
	snprintf(sep, sizeof sep, "%s/separated", out);
	if (mkdir(out, 0777) != 0 && errno != EEXIST) {
		log_error("cannot create %s: %s", out, strerror(errno));
		return 1;
	}
	err = plan_defaults(&plan);
	if (err)
		return 1;
	plan.roi_w = plan.roi_h = roi;
	if (polarized)
		plan.passes |=
		        1u << PLAN_PASS_CROSSED | 1u << PLAN_PASS_PARALLEL;
	snprintf(plan.sample, sizeof plan.sample, "%s", sample);
	log_info("starting %s", simbin);
	const char *extra[] = {"--sample", sample, NULL};
	err = demo_sim_start(&sim, simbin, extra);
	if (err) {
		plan_clear(&plan);
		return 1;
	}
	char spec[320];
	snprintf(spec, sizeof spec, "sim:%s", sim.link);
	so.controller = spec;
	so.sim_endpoint = sim.socket;
	err = session_open(&s, &so, 1);
	if (!err)
		err = plan_check(&plan, &s.rig, 0, 0);
	co.dir = dataset;
	if (!err) {
		log_info("capturing %zu directions x %u exposures of '%s' at "
		         "%ux%u into %s",
		         plan.ndirs, plan.nexposures, sample, roi, roi,
		         dataset);
		err = capture_run(&s, &plan, &co, &st);
	}
	session_close(&s);
	demo_sim_stop(&sim);
	plan_clear(&plan);
	if (err)
		return err == OGM_ERR_INTERRUPTED ? 130 : 1;
	printf("capture: %u directions, %u frames, %.2f h of rig time in "
	       "%.1f s\n",
	       st.directions_done, st.frames, st.rig_us / 3.6e9, st.wall_s);
	/* The processing commands, exactly as a user would run them. */
	{
		char ana[1100], rep[1100], eva[1100];
		snprintf(ana, sizeof ana, "%s/analysis", out);
		snprintf(rep, sizeof rep, "%s/report", out);
		snprintf(eva, sizeof eva, "%s/evaluation", out);
		char *sargv[] = {"separate", "--force", dataset, sep, NULL};
		char *aargv[] = {"analyze", dataset, sep, ana, NULL};
		char *eargv[] = {"evaluate", "--dataset", dataset,
		                 sep,        eva,         NULL};
		char *rargv[] = {"report",     "--separated", sep,
		                 "--analysis", ana,           "--input",
		                 dataset,      "--force",     "--evaluation",
		                 eva,          rep,           NULL};
		int nr = 11;
		log_info("ogm separate %s %s", dataset, sep);
		if (cmd_separate(4, sargv) != 0)
			return 1;
		log_info("ogm analyze %s %s %s", dataset, sep, ana);
		if (cmd_analyze(4, aargv) != 0)
			return 1;
		if (polarized) {
			log_info("ogm evaluate --dataset %s %s %s", dataset,
			         sep, eva);
			if (cmd_evaluate(5, eargv) != 0)
				return 1;
		} else {
			/* no polarized passes: no Table 3 */
			rargv[8] = rep;
			rargv[9] = NULL;
			nr = 9;
		}
		log_info("ogm report ... %s", rep);
		if (cmd_report(nr, rargv) != 0)
			return 1;
		printf("dataset:   %s\nseparated: %s\nanalysis:  %s\n"
		       "report:    %s/index.html\n",
		       dataset, sep, ana, rep);
	}
	return 0;
}
