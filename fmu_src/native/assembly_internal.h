/* Internal interface of assembly.c (the coupled rows and the integrator split) for flutter.c (the
 * linear system); it works on coupling.h's matrices and assembly_loads.h's layout. */
#ifndef NATIVE_ASSEMBLY_INTERNAL_H
#define NATIVE_ASSEMBLY_INTERNAL_H

#include <stddef.h>

#include "assembly.h"
#include "basis.h"
#include "coupling.h"

/* The coupled system up to the integrator split (A_bar, B_bar, A0, A_lin, e, B_in) into s, with
 * w's scratch filled; the configuration must have passed nat_config_check. */
int nat_assemble_linear_(nat_system *s, nat_coupling_ *w, const nat_basis *b, const nat_config *c, char *msg,
                         size_t msg_len);

/* Ensure s's block holds at least the layout for c (allocating if needed) and lay it out. */
int nat_system_reserve_(nat_system *s, nat_coupling_ *w, const nat_basis *b, const nat_config *c, char *msg,
                        size_t msg_len);

#endif
