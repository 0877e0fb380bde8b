"""Latency per link of a netns deployment, from summary.json (plot_report.py
and netns_test use it; no plotting here, so it needs no matplotlib)."""


def link_latency(s):
    """Per link of a netns deployment (writer host -> reader host, or within a
    host): [(link, topic, reader, stats)], from summary.json's
    latency_by_reader_us and deployment.placement. The writer of quad/<c>/...
    is component c; a reader instance is the placement key it starts with
    (attitude_b flies where attitude does)."""
    dep, by_reader = s.get("deployment"), s.get("latency_by_reader_us")
    if not dep or not by_reader:
        return []
    place = dep.get("placement", {})

    def host_of(instance):
        keys = [k for k in place if instance == k or instance.startswith(k + "_")]
        return place[max(keys, key=len)] if keys else None

    rows = []
    for reader, topics in sorted(by_reader.items()):
        rhost = host_of(reader)
        for topic, st in sorted(topics.items()):
            parts = topic.split("/")
            whost = place.get(parts[1]) if len(parts) > 2 else None
            if rhost is None or whost is None:
                continue
            link = f"{whost} -> {rhost}" if whost != rhost else f"within {whost}"
            rows.append((link, topic, reader, st))
    return rows
