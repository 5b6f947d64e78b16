# Objects of the library's 'contactdb' set: the 16 real ContactDB objects (assets/objects/contactdb).
set: contactdb
