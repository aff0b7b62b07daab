/* profile.h - a camera profile: what `ogm characterize` measured, as a
 * versioned JSON file the merge, capture and normalization use
 *
 * {"format": "ogm-camera-profile", "version": 1, "camera": URI, "name",
 *  "mode", "format_name", "gain", "temperature_c" (null: unknown),
 *  "date" (UTC, ISO 8601), "width", "height", "bit_depth", "channels",
 *  "channel": [{"K_dn_per_e", "read_noise_e", "dark_current_e_s",
 *  "black_level_dn", "saturation_e", "saturation_dn", "full_well_e",
 *  "linearity_error_pct",
 *  "dsnu_e", "prnu_pct", "snr_max", "dynamic_range_db"}, ...],
 *  "colour_matrix": [[3], [3], [3]] or absent (camera RGB -> linear
 *  Rec.709, colour.h), "chart_delta_e2000": {"before": [24], "after":
 *  [24]} with the matrix, "response": [[256] per channel] or absent
 *  (an 8-bit camera's ln-exposure curve, response.h), "maps": {"dark":
 *  {"file", "sha256"}, "prnu": {"file", "sha256"}, "frames"} or absent
 *  (the per-pixel maps of fpnmap.h, files next to the profile: "file" is
 *  a name in the profile's folder)}
 * Version 2 added "maps"; version 1 files (no maps) still read.
 * A profile `ogm calibrate --profile` writes of a non-linear 8-bit camera
 * has the response and an empty "channel" list (the linear model's
 * numbers do not apply behind the camera's tone curve).
 * A reader refuses other formats and versions it does not know.
 */
#ifndef OGM_PROFILE_H
#define OGM_PROFILE_H

#include <stddef.h>
#include <stdint.h>

#include "camera/camera.h"           // struct camera_sensor
#include "radiometry/characterize.h" // struct characterize_channel
#include "radiometry/response.h"     // struct response

#define PROFILE_VERSION 2 /* written; 1 and 2 are read */
#define PROFILE_PATCHES 24

struct profile {
	char camera[160];     /* URI it was measured with */
	char name[96];        /* model */
	char mode[64];        /* e.g. "trigger" / "software" */
	char format[32];      /* pixel format asked for, e.g. "auto" */
	double gain;          /* analogue gain multiplier (1: unity) */
	double temperature_c; /* NAN: unknown */
	char date[32];        /* UTC of the measurement */
	uint32_t width, height;
	unsigned bit_depth, channels;
	struct characterize_channel ch[3];
	int has_colour;
	double colour[3][3];
	double de_before[PROFILE_PATCHES], de_after[PROFILE_PATCHES];
	int has_response;
	struct response response;
	int has_maps;                        /* per-pixel maps (fpnmap.h) */
	char dark_file[128], prnu_file[128]; /* names in the profile's folder */
	char dark_sha256[65], prnu_sha256[65];
	unsigned map_frames; /* frames averaged into each */
};

struct fpnmap;

/* A profile of a characterization (camera fields left empty). */
void profile_from_result(const struct characterize_result *r,
                         struct profile *p);

/* A response-only profile of an 8-bit camera (`ogm calibrate
 * --profile`; camera fields left empty). */
void profile_from_response(const struct response *r, uint32_t width,
                           uint32_t height, struct profile *p);
/* p->date = now (UTC, ISO 8601). */
void profile_stamp(struct profile *p);

/* 1 when the profile has the linear model's numbers (a characterized
 * camera), 0 for a response-only profile. */
int profile_has_sensor(const struct profile *p);

/* The merge's sensor model from the profile: gain 1/K, read noise in DN,
 * black, dark current and white (the lowest channel's full-well level)
 * averaged over the channels where the model has one value; measured. */
void profile_sensor(const struct profile *p, struct camera_sensor *s);

/* Write (temporary name + rename) and read. OGM_ERR_IO, OGM_ERR_NOT_FOUND,
 * OGM_ERR_FORMAT (not a profile, a newer version, a bad field: msg names
 * it). */
int profile_save(const struct profile *p, const char *path, char *msg,
                 size_t len);
int profile_load(const char *path, struct profile *p, char *msg, size_t len);

/* Write the maps as DIR/dark_map.exr and DIR/prnu_map.exr (DIR: the
 * folder profile_path will be saved in) and reference them, with their
 * SHA-256, in p (saved afterwards with profile_save). fpnmap_save's and
 * the digest's errors. */
int profile_maps_save(struct profile *p, const char *profile_path,
                      const struct fpnmap *m, char *msg, size_t len);
/* The maps of the profile p that was read from profile_path, checked
 * against their recorded SHA-256 and the profile's size, with the
 * profile's dark current (fpnmap_clear releases them). OGM_ERR_NOT_FOUND
 * with a message when p has none, fpnmap_load's errors. */
int profile_maps_load(const struct profile *p, const char *profile_path,
                      struct fpnmap *m, char *msg, size_t len);

#endif /* OGM_PROFILE_H */
