/* The coupled aeroelastic system of the Zhao & Hu (2004) ROM (its record: system.h), assembled in
 * C from the lattice basis (basis.h) for one section, ROM, flap, gust setting and speed U: the
 * arrays of airfoil_rom.aeroelastic.aeroelastic_system (Eqs. 30-38, the R-mode ROM with the static
 * correction of Eq. A.4, the flap and its actuator, structural damping, the uniform and the
 * convected gust) and the load rows of AeroelasticSystem.load_rows (Eq. 30). */
#ifndef NATIVE_ASSEMBLY_H
#define NATIVE_ASSEMBLY_H

#include <stddef.h>

#include "assembly_loads.h"
#include "basis.h"
#include "system.h"

/* SectionParams.__post_init__ and FlapParams.__post_init__ (hinge, omega, zeta; the critical
 * damping gap), in the library's order and with its messages: NAT_OK or NAT_EINVAL. */
int nat_section_check(const nat_section *s, char *msg, size_t msg_len);
int nat_flap_check(const nat_flap *f, char *msg, size_t msg_len);

/* The library's validation of the configuration against the basis, in the library's order and
 * with its messages: SectionParams, FlapParams, RomParams.n_modes, U, check_mode_count,
 * flap_geometry. NAT_OK or NAT_EINVAL. */
int nat_config_check(const nat_basis *b, const nat_config *c, char *msg, size_t msg_len);

/* Assemble the system (airfoil_rom.aeroelastic_system with full = False). *s must be zeroed
 * before its first use (nat_system s = {0}); a later call reuses its memory when the sizes
 * allow (a change of U allocates nothing). On failure *s keeps no half-built arrays that look
 * valid: s->n is 0. Free with nat_system_free. */
int nat_system_assemble(nat_system *s, const nat_basis *b, const nat_config *c, char *msg, size_t msg_len);

void nat_system_free(nat_system *s);

/* The hinge (a panel edge) that airfoil_rom.flap.flap_geometry moves a requested hinge to, and
 * the first chord element of the flap; NAT_EINVAL with the library's message if none. */
int nat_flap_geometry(int n_chord, double hinge, double *hinge_used, int *first_panel, char *msg,
                      size_t msg_len);

#endif
