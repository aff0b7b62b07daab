/* dataset.h - the import format (directions.csv + EXRs) and dataset layout
 *
 * Import format (docs/formats.md): a directory with directions.csv,
 *
 *   theta_deg,phi_deg,file
 *   0,0,t000_p000.exr
 *   15,180,t015_p180.exr
 *
 * one row per light direction, `file` relative to the directory, each a
 * linear RGB float EXR holding the white-normalized reflectance factor.
 * Rules checked by the reader, each failure an OGM_ERR_PARSE whose message
 * carries the CSV line number: the header must be exactly
 * `theta_deg,phi_deg,file` (a UTF-8 BOM, CRLF line ends, blank lines and
 * spaces around fields are accepted; fields may be double-quoted as in RFC
 * 4180); three fields per row; angles are finite decimal numbers with
 * 0 <= theta <= 90 and -360 <= phi <= 360; `file` is non-empty, relative,
 * without "." or ".." components; no two rows have the same direction or
 * the same file base name (outputs are named after it); at least one row.
 *
 * A capture dataset (written by `ogm capture`) holds one import-format
 * directory per pass under DATASET/reflectance/<pass>/; dataset_open
 * accepts either.
 *
 * Errors: every function that can fail takes `char *msg, size_t len` last,
 * returns OGM_OK or a negative enum ogm_err and on failure leaves the
 * message in msg (len bytes; msg NULL or len 0: no text).
 */
#ifndef OGM_DATASET_H
#define OGM_DATASET_H

#include <stddef.h>
#include <stdint.h>

#define DATASET_CSV "directions.csv"
#define DATASET_MAX_DIRECTIONS 100000

/* One row of directions.csv. */
struct ogm_direction {
	double theta_deg; /* light elevation from the sample normal */
	double phi_deg;   /* light azimuth */
	const char *file; /* as written in the CSV (relative) */
	const char *base; /* its base name: the output file name */
	const char *path; /* directory + "/" + file: what to open */
	int line;         /* CSV line number, for messages */
	/* What the dataset's manifest records for the file (after
	 * dataset_attach_manifest; recorded 0: nothing). */
	int recorded;
	int64_t size;    /* bytes, -1 unknown */
	char sha256[65]; /* lowercase hex */
};

enum dataset_kind {
	DATASET_IMPORT,  /* IN is an import-format directory */
	DATASET_CAPTURE, /* IN is a capture dataset, pass dir chosen */
};

struct dataset;
struct ogm_digest; /* common/digest.h */

/* Parses directions.csv text (SIZE bytes, need not be NUL-terminated);
 * DIR is the directory paths are relative to (may be "" for none). The
 * fuzz target calls this. Caller frees *out. */
int dataset_parse_csv(const char *buf, size_t size, const char *dir,
                      struct dataset **out, char *msg, size_t len);
/* Reads DIR/directions.csv. */
int dataset_read_dir(const char *dir, struct dataset **out, char *msg,
                     size_t len);
/* IN is an import dir (has directions.csv) or a capture dataset (has
 * reflectance/PASS/directions.csv; PASS NULL = "sample"). OGM_ERR_NOT_FOUND
 * with a message saying what was looked for if neither. */
int dataset_open(const char *in, const char *pass, struct dataset **out,
                 char *msg, size_t len);
void dataset_free(struct dataset *ds);

/* Attaches to every row the size and SHA-256 recorded for its file by the
 * manifest.json of the capture dataset that holds the rows' directory
 * (manifest_read_enclosing), for readers to check as they read (dataset_check).
 * The manifest must record every row's file, and every file it records
 * in that directory must be a row: otherwise OGM_ERR_CRC naming the file.
 * Rows in no dataset (import data has no manifest): OGM_OK, nothing
 * attached. */
int dataset_attach_manifest(struct dataset *ds, char *msg, size_t len);
/* A check (common/digest.h) of row i's file against its record, or *out =
 * NULL for a row with nothing recorded. Caller frees it. */
int dataset_check(const struct dataset *ds, int i, struct ogm_digest **out,
                  char *msg, size_t len);

/* dataset_check for every row, in a new array of dataset_count entries
 * (NULL where nothing is recorded); NULL-safe dataset_checks_free. */
int dataset_checks_new(const struct dataset *ds, struct ogm_digest ***out,
                       char *msg, size_t len);
/* Finishes every check of the array (bytes not read yet are read now):
 * OGM_ERR_CRC naming the first file that differs from its record. */
int dataset_checks_finish(const struct dataset *ds, struct ogm_digest **checks,
                          char *msg, size_t len);
void dataset_checks_free(const struct dataset *ds, struct ogm_digest **checks);

int dataset_count(const struct dataset *ds);
/* Row i (0 <= i < count) in CSV order; owned by ds. */
const struct ogm_direction *dataset_at(const struct dataset *ds, int i);
/* The directory the rows are relative to. */
const char *dataset_dir(const struct dataset *ds);
enum dataset_kind dataset_kind(const struct dataset *ds);
/* Index of the row with this direction (within 1e-6 deg; phi compared
 * modulo 360), or -1. */
int dataset_find(const struct dataset *ds, double theta_deg, double phi_deg);
/* Index of the row whose base name is BASE, or -1. */
int dataset_find_base(const struct dataset *ds, const char *base);

/* The project's file name for a direction: t%03d_p%03d.exr of the angles
 * rounded to integer degrees (phi taken modulo 360). */
void dataset_filename(char *buf, size_t len, double theta_deg, double phi_deg);

/* Writes DIR/directions.csv atomically for n rows (files relative). */
int dataset_write_csv(const char *dir, const double *theta_deg,
                      const double *phi_deg, const char *const *files, int n,
                      char *msg, size_t len);

#endif /* OGM_DATASET_H */
