/* demo.c - a simulated rig: ogm-sim serve as a child process, and the
 * capture of `ogm demo` on it (see demo.h) */
#include "cli/cmd_args.h"
#include "cli/demo.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "acquire/capture.h" // capture_run
#include "common/outdir.h"   // ogm_outdir_durable
#include "util/log.h"
#include "ogm_err.h"
#include "rig/plan.h"     // plan_defaults, plan_check
#include "link/session.h" // session_open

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
		cmd_args_error("ogm: cannot run %s: %s", ogm_sim,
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

/* The filesystem holding dir to disk (syncfs: the files written under it
 * unsynced, their renames and directories too). */
static int sync_tree(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);

	if (fd < 0 || syncfs(fd) != 0) {
		log_error("%s: sync: %s", dir, strerror(errno));
		if (fd >= 0)
			close(fd);
		return OGM_ERR_IO;
	}
	close(fd);
	return OGM_OK;
}

int demo_truth(const struct demo_truth_opts *o)
{
	char size[48], cam[64], stage[32];
	const char *argv[16];
	int n = 0, status;
	pid_t pid;

	snprintf(size, sizeof size, "%ux%u", o->width, o->height);
	snprintf(cam, sizeof cam, "%.17g,%.17g", o->camera_theta_deg,
	         o->camera_phi_deg);
	snprintf(stage, sizeof stage, "%.17g", o->stage_deg);
	argv[n++] = o->simbin;
	argv[n++] = "truth";
	argv[n++] = "--sample";
	argv[n++] = o->sample;
	argv[n++] = "--size";
	argv[n++] = size;
	argv[n++] = "--seed";
	argv[n++] = "1"; /* ogm-sim serve's default, which the demo runs */
	argv[n++] = "--camera";
	argv[n++] = cam;
	argv[n++] = "--stage";
	argv[n++] = stage;
	argv[n++] = o->directions;
	argv[n++] = o->out;
	argv[n] = NULL;
	pid = fork();
	if (pid < 0) {
		log_error("fork: %s", strerror(errno));
		return OGM_ERR_IO;
	}
	if (pid == 0) {
		/* one syncfs below instead of an fsync per file: 1300 files
		 * took 26 s with them, 6 s without (ogm-sim truth at 16 x 16
		 * here under load) */
		setenv("OGM_NO_FSYNC", "1", 1);
		execv(o->simbin, (char *const *)argv);
		cmd_args_error("ogm: cannot run %s: %s", o->simbin,
		               strerror(errno));
		_exit(127);
	}
	while (waitpid(pid, &status, 0) < 0)
		if (errno != EINTR) {
			log_error("waitpid: %s", strerror(errno));
			return OGM_ERR_IO;
		}
	if (!WIFEXITED(status) || WEXITSTATUS(status)) {
		log_error("%s truth failed (status %d)", o->simbin,
		          WIFEXITED(status) ? WEXITSTATUS(status) : -1);
		return OGM_ERR_IO;
	}
	return ogm_outdir_durable() ? sync_tree(o->out) : OGM_OK;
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

/* A TCP port on 127.0.0.1 nobody listens on now, as text. */
static int free_port(char *buf, size_t cap)
{
	struct sockaddr_in a = {.sin_family = AF_INET};
	socklen_t n = sizeof a;
	int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);

	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) ||
	    getsockname(fd, (struct sockaddr *)&a, &n)) {
		log_error("no free TCP port for the PTP/IP camera: %s",
		          strerror(errno));
		if (fd >= 0)
			close(fd);
		return OGM_ERR_IO;
	}
	close(fd);
	snprintf(buf, cap, "%u", (unsigned)ntohs(a.sin_port));
	return OGM_OK;
}

int demo_capture(const struct demo_capture_opts *o, struct capture_stats *stats)
{
	const char *dataset = o->dataset, *sample = o->sample;
	unsigned roi = o->roi, roi_h = o->roi_h ? o->roi_h : o->roi;
	struct demo_sim sim;
	struct session_opts so = {0};
	struct capture_opts co = {.yes = 1, .progress = -1};
	struct capture_stats st;
	struct session s;
	struct plan plan;
	int err;

	err = o->plan ? plan_load(&plan, o->plan) : plan_defaults(&plan);
	if (err)
		return err;
	plan.roi_w = roi;
	plan.roi_h = roi_h;
	if (o->polarized)
		plan.passes |=
		        1u << PLAN_PASS_CROSSED | 1u << PLAN_PASS_PARALLEL;
	snprintf(plan.sample, sizeof plan.sample, "%s", sample);
	int gige = o->camera && !strcmp(o->camera, "genicam");
	if (gige)
		snprintf(plan.camera, sizeof plan.camera, "genicam:127.0.0.1");
	log_info("starting %s", o->simbin);
	const char *extra[8] = {"--sample", sample, NULL};
	char port[16], size[32];
	if (gige) {
		extra[2] = "--gige";
		extra[3] = "127.0.0.1";
	} else if (o->camera && !strcmp(o->camera, "gphoto2")) {
		/* the DSLR's frames are the ROI's size: its sensor */
		err = free_port(port, sizeof port);
		if (err) {
			plan_clear(&plan);
			return err;
		}
		snprintf(size, sizeof size, "%ux%u", roi, roi_h);
		extra[2] = "--ptpip";
		extra[3] = port;
		extra[4] = "--ptp-size";
		extra[5] = size;
		snprintf(plan.camera, sizeof plan.camera,
		         "gphoto2:ptpip:127.0.0.1:%s", port);
		plan.trigger_level = 0; /* the camera times its exposure */
	}
	err = demo_sim_start(&sim, o->simbin, extra);
	if (err) {
		plan_clear(&plan);
		return err;
	}
	char spec[320];
	snprintf(spec, sizeof spec, "sim:%s", sim.link);
	so.controller = spec;
	so.sim_endpoint = sim.socket;
	char smsg[512];
	err = session_open(&s, &so, 1, smsg, sizeof smsg);
	if (err)
		log_error("%s", smsg);
	if (!err)
		err = plan_check(&plan, &s.rig, 0, 0);
	co.dir = dataset;
	if (!err) {
		log_info("capturing %zu directions x %u exposures of '%s' at "
		         "%ux%u into %s",
		         plan.ndirs, plan.nexposures, sample, roi, roi_h,
		         dataset);
		char cmsg[1400];
		err = capture_run(&s, &plan, &co, &st, cmsg, sizeof cmsg);
		if (err)
			log_msg(err == OGM_ERR_INTERRUPTED ? LOG_WARN
			                                   : LOG_ERROR,
			        "%s", cmsg);
	}
	session_close(&s);
	demo_sim_stop(&sim);
	plan_clear(&plan);
	if (!err)
		*stats = st;
	return err;
}
