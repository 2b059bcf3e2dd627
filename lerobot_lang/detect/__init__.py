"""LanguagePolicies' detector for the lang_tabletop sim (issue 18): a heat-map detector trained from sim
renders on any dataset with a camera and ``observation.objects`` (:mod:`.model`, :mod:`.training`),
scored on unseen scenes (:mod:`.evaluation`)."""
