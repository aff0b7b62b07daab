/* hdrcmd.h - the file commands of the HDR part (see hdrcmd.c) */
#ifndef OGM_HDRCMD_H
#define OGM_HDRCMD_H

/* `ogm merge`: a bracket of raw frame EXRs -> one HDR EXR + mask. */
int cmd_merge(int argc, char **argv);
/* `ogm normalize`: sample HDR + white HDR -> reflectance factor EXR. */
int cmd_normalize(int argc, char **argv);
/* `ogm calibrate`: an 8-bit camera's response curve from a bracket. */
int cmd_calibrate(int argc, char **argv);

#endif /* OGM_HDRCMD_H */
