/* bracketfile.h - one bracket's raw frames in one EXR, to merge it again
 *
 * What `ogm capture` keeps with the plan key keep_brackets and `ogm
 * remerge` reads (docs/formats.md, "Kept brackets"): a float32 EXR with
 * one layer per frame (f00.R, f00.G, f00.B, f01.R, ... or f00.Y for a
 * grey camera) holding the camera's raw DN exactly (integers, black level
 * included, nothing subtracted), and as attributes everything the merge
 * used: each frame's exposure and metadata, the sensor model (gain, read
 * noise, black and white level as doubles, so a re-merge gets the very
 * numbers of the first), the saturation margin, the iterations, the SNR
 * limit, the dark frames averaged, the camera's analogue gain.
 *
 * Functions return OGM_OK or an enum ogm_err and leave the reason in msg
 * (len bytes, may be NULL).
 */
#ifndef OGM_BRACKETFILE_H
#define OGM_BRACKETFILE_H

#include <stddef.h>
#include <stdint.h>

#include "radiometry/hdr.h" // struct hdr_params, HDR_MAX_FRAMES

/* One frame of a kept bracket (struct camera_frame's metadata). */
struct bracketfile_frame {
	uint16_t *data; /* width*height*channels DN, channels interleaved */
	uint32_t exposure_us;
	int exposure_reported; /* 1: the device reported exposure_us */
	uint32_t seq, driver_seq;
	int64_t timestamp_us;                     /* host clock, completed */
	int64_t trigger_start_us, trigger_end_us; /* controller, -1 unknown */
};

struct bracketfile {
	int width, height;
	unsigned channels; /* 3 (R, G, B) or 1 (Y) */
	unsigned n;
	struct bracketfile_frame fr[HDR_MAX_FRAMES];
	struct hdr_params hp; /* the merge's model and settings */
	unsigned dark_frames; /* frames averaged into each dark */
	double camera_gain;   /* analogue gain multiplier (0 unknown) */
	int nonlinear;        /* merged through a response curve instead */
	double theta_deg, phi_deg;
	char pass[32];
	double polarizer_deg; /* the light polarizer's reported angle */
	int analyzer_in;
	int win[4]; /* the ROI on the sensor: x, y, sensor w, h (w 0: none) */
	const char *owner, *comments; /* EXR owner, comments (NULL: none);
	                                 not read back */
	int owned; /* the data was allocated by bracketfile_read */
};

/* Write b as path (atomic, ogm_exr_write). b's data is only read. */
int bracketfile_write(const char *path, const struct bracketfile *b, char *msg,
                      size_t len);
/* Read path into *b (bracketfile_clear() releases it, also on error).
 * OGM_ERR_FORMAT, naming the file and what is wrong, for a file that is
 * not a kept bracket (a missing frame layer or attribute, a value that is
 * not raw DN); the EXR reader's errors. */
int bracketfile_read(const char *path, struct bracketfile *b, char *msg,
                     size_t len);
void bracketfile_clear(struct bracketfile *b);

#endif /* OGM_BRACKETFILE_H */
