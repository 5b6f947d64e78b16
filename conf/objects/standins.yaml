# Objects of the library's 'standins' set: the 16 generated stand-ins of the ContactDB objects (<name>_standin).
set: standins
