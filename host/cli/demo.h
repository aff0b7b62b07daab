/* demo.h - a simulated rig: ogm-sim serve as a child process, and the
 * capture of `ogm demo` on it
 *
 * demo_sim_start() runs build/bin/ogm-sim serve as a child with sockets
 * in a fresh temporary directory (the tests use it too); demo_capture()
 * captures the default plan (the paper's 648 directions x 6 exposures,
 * dark + white + sample) of a simulated sample at a small ROI in virtual
 * time on one. `ogm demo` (cmd_demo.c) then processes that dataset.
 */
#ifndef OGM_DEMO_H
#define OGM_DEMO_H

#include <stddef.h>
#include <sys/types.h>

struct capture_stats;

/* A running ogm-sim serve child with its sockets (also used by tests). */
struct demo_sim {
	pid_t pid;
	char dir[256];    /* temporary directory holding the sockets */
	char link[300];   /* controller link socket */
	char socket[300]; /* endpoint socket */
};

/* Start `ogm_sim serve --link .. --socket .. extra...` (extra may be
 * NULL-terminated list or NULL) and wait until both sockets accept.
 * OGM_OK, OGM_ERR_NOT_FOUND (no binary), OGM_ERR_TIMEOUT. */
int demo_sim_start(struct demo_sim *d, const char *ogm_sim,
                   const char *const *extra);
/* SIGTERM, wait, remove the sockets and the directory. */
void demo_sim_stop(struct demo_sim *d);
/* Path of ogm-sim next to the running ogm (buf of cap bytes). */
int demo_find_sim(char *buf, size_t cap);

/* The simulator's exact components for a captured sample (`ogm-sim
 * truth`, the `ogm separate` layout) at the capture's size and geometry,
 * for the same file names. */
struct demo_truth_opts {
	const char *simbin, *sample;
	unsigned width, height;
	double camera_theta_deg, camera_phi_deg, stage_deg;
	const char *directions; /* a directions.csv (theta_deg,phi_deg,file) */
	const char *out;
};

/* Runs ogm-sim truth and waits: OGM_OK, or OGM_ERR_IO (logged). */
int demo_truth(const struct demo_truth_opts *o);

/* What `ogm demo` captures. */
struct demo_capture_opts {
	const char *simbin; /* the ogm-sim binary */
	const char *sample; /* simulated sample ("silk-red") */
	unsigned roi;       /* images of roi x roi_h pixels */
	unsigned roi_h;     /* 0: roi (square) */
	int polarized;      /* add the crossed and parallel passes */
	/* NULL/"sim": the endpoint camera; "genicam": ogm-sim also serves
	 * its camera as a GigE Vision camera on 127.0.0.1 and the capture
	 * goes through Aravis; "gphoto2": ogm-sim's PTP/IP camera through
	 * libgphoto2, released by the controller's trigger */
	const char *camera;
	const char *dataset; /* the capture dataset to write */
	const char *plan;    /* a plan file instead of the default plan
	                        (NULL); roi, sample and the passes as above */
};

/* Starts ogm-sim with the sample, captures the default plan into
 * o->dataset and stops ogm-sim. OGM_OK with *stats filled, or the error
 * that stopped it (logged); OGM_ERR_INTERRUPTED after Ctrl-C. */
int demo_capture(const struct demo_capture_opts *o,
                 struct capture_stats *stats);

#endif /* OGM_DEMO_H */
