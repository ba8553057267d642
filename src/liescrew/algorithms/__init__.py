"""Layer 3, the algorithms: each written once over arrays with the batch axis last (Featherstone-shaped, one
forward and one backward pass): RNEA, CRBA, ABA, the Coriolis recursion, their derivatives, the regressor, the
Lagrangian path of eq. 6.9, Jacobians, centroidal quantities, task space and contacts. Every backend runs these
same functions (:mod:`liescrew.codegen` traces them). Imports only the layers below.
"""
